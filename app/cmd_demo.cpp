// `trajdiff demo`: the README's main job. Makes sure the demo dataset exists (generated
// deterministically on first use), then opens the studio on it with the demo checkpoint — or, with no
// display, renders the demo figure off screen and prints its path.
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/error.hpp"
#include "engine/data/features.hpp"
#include "engine/model/config.hpp"

namespace td::app {
namespace fs = std::filesystem;
using namespace td::engine;

namespace {
int callCommand(int (*fn)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return fn(static_cast<int>(args.size()), argv.data());
}
}  // namespace

// The demo's fixed recipe: 8 logs of the `small` preset from seed 2026 (docs/results.md).
constexpr int kDemoLogs = 8;
constexpr int kDemoSeed = 2026;

int cmdDemo(int argc, char** argv) {
  Args args(argc, argv, 1, {"headless"});
  if (args.help()) {
    std::cout << "usage: trajdiff demo [--data DIR] [--ckpt FILE] [--out FIG.png] [--headless]\n"
                 "  Generates the demo dataset on first use (" << kDemoLogs << " logs, seed " << kDemoSeed
              << ", small preset; default DIR: out/demo-data), then opens the studio on it with the demo\n"
                 "  checkpoint (assets/demo/trajdiff_small.ckpt). With no display (or --headless) it renders\n"
                 "  the demo figure off screen (default out/demo.png) and prints its path.\n";
    return 0;
  }
  args.allowOnly({"data", "ckpt", "out", "headless"});
  const std::string data = args.get("data", "out/demo-data");
  const std::string ckpt = args.get("ckpt", (fs::path(model::assetsDir()) / "demo" / "trajdiff_small.ckpt").string());
  if (!fs::exists(fs::path(data) / "dataset.json") || !fs::exists(fs::path(data) / "splits")) {
    std::cerr << "demo: generating the demo dataset in " << data << " (first run only)\n";
  }
  // gen resumes: finished logs are kept, so this is cheap when the dataset is complete.
  int rc = callCommand(cmdGen, {"gen", "--out", data, "--logs", std::to_string(kDemoLogs), "--seed",
                                std::to_string(kDemoSeed), "--config", "small", "--quiet"});
  if (rc != 0) return rc;
  std::vector<std::string> model;
  if (fs::exists(ckpt)) {
    model = {"--ckpt", ckpt};
  } else {
    std::cerr << "demo: warning: no demo checkpoint at " << ckpt
              << "; using an UNTRAINED small model (train one: see docs/results.md)\n";
    model = {"--random-init", "small"};
  }
  const char* display = std::getenv("DISPLAY");
  const bool headless = args.has("headless") || !display || !*display;
  if (!headless) {
    std::vector<std::string> a = {"studio", "--data", data};
    a.insert(a.end(), model.begin(), model.end());
    return callCommand(cmdStudio, a);
  }
  auto set = data::TrainingSet::open(data, "test");
  if (set.size() == 0) throw Error(data + ": the demo test split has no usable scene");
  const std::string out = args.get("out", "out/demo.png");
  std::vector<std::string> a = {"render", "--data", data, "--token", set.token(set.size() / 2),
                                "--view", "panel-grid", "--k", "10", "--seed", "0", "--size", "2048x1024",
                                "--out", out};
  a.insert(a.end(), model.begin(), model.end());
  rc = callCommand(cmdRender, a);
  if (rc != 0) return rc;
  std::cout << fs::absolute(out).string() << "\n";
  return 0;
}

}  // namespace td::app
