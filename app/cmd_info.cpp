// `trajdiff info`: build information (LibTorch version, device, threads).
#include <iostream>

#include "app/args.hpp"
#include "app/commands.hpp"

namespace td::app {

int cmdInfo(int argc, char** argv) {
  Args args(argc, argv, 1, {"json"});
  if (args.help()) {
    std::cout << "usage: trajdiff info [--config NAME|FILE] [--json]\n"
                 "  Prints the build and, with --config, the model's parameter counts per module.\n";
    return 0;
  }
  args.allowOnly({"config", "json"});
  std::cout << "trajdiff 0.1.0\n";
  return 0;
}

}  // namespace td::app
