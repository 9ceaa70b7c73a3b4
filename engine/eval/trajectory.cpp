// Trajectory validation, ego-frame -> global conversion and 10 Hz interpolation.
#include "engine/eval/trajectory.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace td::engine::eval {

void validateTrajectory(const std::vector<Pose2>& poses, const std::string& source) {
  if (poses.size() != static_cast<size_t>(kNumTrajectoryPoses))
    throw InputError(source, "expected " + std::to_string(kNumTrajectoryPoses) +
                                 " poses (4 s at 0.5 s), got " + std::to_string(poses.size()));
  for (size_t i = 0; i < poses.size(); ++i) {
    const Pose2& p = poses[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.heading))
      throw InputError(source, "pose " + std::to_string(i) + " is not finite (NaN or inf)");
  }
}

EgoState initialEgoState(const EgoInitialState& ego) {
  EgoState s;
  s.x = ego.rearAxle.x;
  s.y = ego.rearAxle.y;
  s.heading = ego.rearAxle.heading;
  s.vx = ego.vx;
  s.vy = ego.vy;
  s.ax = ego.ax;
  s.ay = ego.ay;
  return s;
}

std::vector<Pose2> referencePoses(const EgoInitialState& ego, const std::vector<Pose2>& poses,
                                  const std::string& source) {
  validateTrajectory(poses, source);
  std::vector<Pose2> knots;
  knots.reserve(kNumTrajectoryPoses + 1);
  knots.push_back(ego.rearAxle);
  for (const Pose2& p : poses) knots.push_back(ego.rearAxle.compose(p));
  // Angular interpolation: unwrap the knot headings, interpolate linearly, wrap the result.
  std::vector<double> h(knots.size());
  h[0] = knots[0].heading;
  for (size_t i = 1; i < knots.size(); ++i)
    h[i] = h[i - 1] + wrapAngle(knots[i].heading - knots[i - 1].heading);
  std::vector<Pose2> out(kNumStates);
  for (int k = 0; k < kNumStates; ++k) {
    // State k at 0.1 k s lies between knots k/5 and k/5 + 1.
    const int j = std::min(k / 5, kNumTrajectoryPoses - 1);
    const double a = (k - 5.0 * j) / 5.0;
    const Pose2& p = knots[j];
    const Pose2& q = knots[j + 1];
    out[k] = Pose2(p.x + a * (q.x - p.x), p.y + a * (q.y - p.y),
                   wrapAngle(h[j] + a * (h[j + 1] - h[j])));
  }
  return out;
}

std::vector<Pose2> readTrajectoryJson(const std::string& path) {
  const std::string text = readFile(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw InputError(path, std::string("not valid JSON: ") + e.what());
  }
  const nlohmann::json* arr = &j;
  if (j.is_object()) {
    if (!j.contains("poses")) throw InputError(path, "JSON object has no \"poses\" array");
    arr = &j["poses"];
  }
  if (!arr->is_array()) throw InputError(path, "expected an array of [x, y, heading] poses");
  std::vector<Pose2> poses;
  for (size_t i = 0; i < arr->size(); ++i) {
    const nlohmann::json& p = (*arr)[i];
    if (!p.is_array() || p.size() != 3)
      throw InputError(path, "pose " + std::to_string(i) + " is not an [x, y, heading] triple");
    double v[3];
    for (int c = 0; c < 3; ++c) {
      if (!p[c].is_number())
        throw InputError(path, "pose " + std::to_string(i) + " component " + std::to_string(c) +
                                   " is not a number (" + p[c].dump() + ")");
      v[c] = p[c].get<double>();
    }
    poses.emplace_back(v[0], v[1], v[2]);
  }
  validateTrajectory(poses, path);
  return poses;
}

}  // namespace td::engine::eval
