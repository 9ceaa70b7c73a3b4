// PDM-scoring trajectories against one dataset scene, written once: the scorer's per-scene cache
// built with the guard every caller needs (a scene without map annotations cannot be scored), and
// the scoring of flat [K][T][3] plans. Used by `trajdiff score`, `trajdiff eval`, the studio core
// and exported figures coloured by score.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "engine/data/scene.hpp"
#include "engine/eval/pdm_score.hpp"

namespace td::engine::eval {

// The scorer's cache of `scene` (pdmSceneFromScene, then buildMetricCache, which runs PDM-Closed).
// A scene without lanes or drivable area (e.g. NAVSIM logs imported without a map) would score 0
// on DAC for every trajectory and give EP no reference, so it is refused: throws InputError naming
// the token, as does a scene the scorer rejects.
std::shared_ptr<const MetricCache> sceneMetricCache(const data::Scene& scene);

// `n` poses (x, y, heading in the ego frame) from a flat array of 3n floats.
std::vector<Pose2> posesFromFlat(const float* xyh, int n);

// Every NAVSIM v1.1 sub-score of each of the `k` trajectories in `trajectories` ([k][numPoses][3],
// ego frame). `source` names them in errors; throws Error when numPoses is not the scorer's 8.
std::vector<PdmResult> scoreTrajectories(const MetricCache& cache, const float* trajectories, int k,
                                         int numPoses, const std::string& source);

}  // namespace td::engine::eval
