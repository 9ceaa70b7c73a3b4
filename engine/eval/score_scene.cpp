// PDM-scoring trajectories against one dataset scene (see score_scene.hpp).
#include "engine/eval/score_scene.hpp"

#include "engine/core/error.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/trajectory.hpp"

namespace td::engine::eval {

std::shared_ptr<const MetricCache> sceneMetricCache(const data::Scene& scene) {
  if (scene.log->map.lanes.empty() || scene.log->map.drivable.empty())
    throw InputError(scene.token,
                     "cannot be PDM-scored: it has no map annotations (lanes and drivable area; "
                     "NAVSIM logs imported without a map have none)");
  return std::make_shared<const MetricCache>(buildMetricCache(pdmSceneFromScene(scene)));
}

std::vector<Pose2> posesFromFlat(const float* xyh, int n) {
  std::vector<Pose2> out;
  out.reserve(size_t(n));
  for (int i = 0; i < n; ++i) out.emplace_back(xyh[3 * i], xyh[3 * i + 1], xyh[3 * i + 2]);
  return out;
}

std::vector<PdmResult> scoreTrajectories(const MetricCache& cache, const float* trajectories, int k,
                                         int numPoses, const std::string& source) {
  if (numPoses != kNumTrajectoryPoses)
    throw Error(source + " has " + std::to_string(numPoses) + " poses, the PDM score needs " +
                std::to_string(kNumTrajectoryPoses));
  std::vector<PdmResult> out;
  out.reserve(size_t(k));
  for (int i = 0; i < k; ++i)
    out.push_back(scoreTrajectory(cache,
                                  posesFromFlat(trajectories + size_t(i) * numPoses * 3, numPoses),
                                  source + " sample " + std::to_string(i)));
  return out;
}

}  // namespace td::engine::eval
