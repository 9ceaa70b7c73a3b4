// A scene an evaluation could not use, with the file at fault and the reason (reported, then skipped).
#pragma once
#include <string>

namespace td::engine::data {

// NAVSIM's run_pdm_score logs such a token and marks its row invalid; we list it and leave it out.
// `file` is the file at fault (log.json, a sensor file), `reason` the problem.
struct SkippedScene {
  std::string token, file, reason;
};

}  // namespace td::engine::data
