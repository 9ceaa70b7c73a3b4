// `--nproc N` on one machine: starts N copies of this binary as ranks 0..N-1 of a torchrun-style
// launch (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR=127.0.0.1, MASTER_PORT=a free port), forwards
// Ctrl-C once to every rank, stops the others when one fails, and returns the launch's exit code.
#pragma once
#include <string>
#include <vector>

namespace td::app {

// `args` are the child's arguments after the binary name (e.g. {"train", "--config", ...}).
int launchLocalRanks(int nproc, const std::vector<std::string>& args);

// A TCP port that was free on 127.0.0.1 a moment ago.
int freeLoopbackPort();

}  // namespace td::app
