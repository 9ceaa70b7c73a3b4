// libFuzzer target: a trajectory JSON file (`trajdiff score --traj`) through readTrajectoryJson and
// the NAVSIM reference-pose interpolation the scorer runs on it. Any input must either give 8 finite
// poses or throw td::engine::InputError naming the file.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/core/error.hpp"
#include "engine/eval/trajectory.hpp"
#include "tests/fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace ev = td::engine::eval;
  const std::string file = td::fuzz::writeInput("traj.json", data, size);
  try {
    const auto poses = ev::readTrajectoryJson(file);
    if (poses.size() != static_cast<size_t>(ev::kNumTrajectoryPoses)) std::abort();
    ev::EgoInitialState ego{};
    const auto ref = ev::referencePoses(ego, poses, file);
    for (const auto& p : ref)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.heading)) std::abort();
  } catch (const td::engine::InputError& e) {
    if (e.file() != file) std::abort();
  }
  return 0;
}
