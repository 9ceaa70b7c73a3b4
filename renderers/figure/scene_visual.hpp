// What a figure shows of one scene and one model run, gathered from the dataset and the planner
// into plain values (no tensors): stitched camera + calibration, LiDAR histogram, target, eval-only
// annotations in the ego frame, the PDM scorer's per-scene cache (eval only) when samples are
// coloured by PDMS, and the PlanResult with its Gaussian target heatmap and focal loss.
#pragma once
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/data/scene.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/runtime/planner.hpp"
#include "renderers/color/png_io.hpp"
#include "renderers/views/bev_view.hpp"

namespace td::render::figure {

struct SceneVisual {
  std::string token;
  Image8 camera;  // stitched RGB at the model's camera size
  std::array<td::engine::data::CameraCalibration, td::engine::data::kNumCameras> calibration;
  int lidarBins = 0;
  float lidarRange = 32.0f;
  std::vector<float> lidar;
  Trajectory target;
  std::vector<float> targetSpeeds;
  BevAnnotations annotations;  // show = false until a style asks for them
  td::engine::runtime::PlanInput input;
  // Eval-only PDM scorer state of this scene (annotations, PDM-Closed reference); set by the
  // figure runner only when samples are coloured by score (building it runs PDM-Closed).
  std::shared_ptr<const td::engine::eval::MetricCache> pdm;
};

struct ModelRun {
  std::string name;  // checkpoint file stem or "random-init:<config>"
  td::engine::runtime::PlanResult plan;
  int heatmapSize = 0;
  std::vector<float> targetHeatmap;  // Gaussian target (Eq. 11) on the model's BEV grid
  double focalLoss = -1;  // Eq. 12 of plan.heatmap against targetHeatmap; -1 without heatmap
};

// One dataset opened for figures: the evaluation side (annotations) and the training-safe features.
class SceneSource {
 public:
  // Throws InputError naming `dataDir` when it is not a dataset.
  SceneSource(const std::string& dataDir, const std::string& preset);
  // Throws Error("token 'T' is not in DIR") for an unknown token.
  SceneVisual load(const std::string& token) const;
  const td::engine::data::EvalSet& evalSet() const;
  // The PDM scorer's cache of a scene (see pdmCacheOf); throws Error naming the token.
  std::shared_ptr<const td::engine::eval::MetricCache> pdmCache(const std::string& token) const;
  std::vector<std::string> tokens() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> m;
};

// The sensor preset whose camera and LiDAR sizes match a model (paper / small / tiny); throws
// Error.
std::string presetForModel(const td::engine::model::ModelConfig& cfg);

// Builds the PDM scorer's cache from a scene's evaluation annotations (engine/eval/from_scene.hpp,
// then buildMetricCache, which runs PDM-Closed). A scene without map annotations (e.g. NAVSIM logs
// imported without a map) or one the scorer refuses throws Error with one line naming the token.
std::shared_ptr<const td::engine::eval::MetricCache> pdmCacheOf(
    const td::engine::data::Scene& scene);

// NAVSIM PDM score in [0, 1] of each trajectory (8 ego-frame poses at 0.5 ... 4.0 s) against the
// scene's cache. `source` names the trajectories in errors; throws Error on another pose count.
std::vector<float> pdmScores(const td::engine::eval::MetricCache& cache,
                             const std::vector<Trajectory>& trajectories,
                             const std::string& source);

ModelRun runModel(const td::engine::runtime::Planner& planner, const std::string& name,
                  const SceneVisual& scene, const td::engine::runtime::PlanRequest& request);

}  // namespace td::render::figure
