// The figure's view model: what a figure shows of one scene and of one model run, as plain values
// (no tensors, no services): stitched camera + calibration, LiDAR histogram, target, eval-only
// annotations in the ego frame; the PlanResult with its Gaussian target heatmap, focal loss and,
// when the studio core scored them, the PDM score of every drawn sample. The studio core
// (studio/scene_service.hpp) fills these from the dataset, the planner and the scorer.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "engine/data/scene.hpp"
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
};

struct ModelRun {
  std::string name;  // "<run folder>/step <N>", a file stem, or "random-init:<config>"
  td::engine::runtime::PlanResult plan;
  int heatmapSize = 0;
  std::vector<float> targetHeatmap;  // Gaussian target (Eq. 11) on the model's BEV grid
  double focalLoss = -1;  // Eq. 12 of plan.heatmap against targetHeatmap; -1 without heatmap
  // PDM score in [0, 1] of each sample at every trace entry 0..numSteps (the last: the K planned
  // trajectories), against the scene's eval-only annotations; empty when the scene was not scored
  // (no map annotations, or nobody asked). Colouring by score reads these and nothing else.
  std::vector<std::vector<float>> stepScores;
  std::string scoreError;  // why stepScores is empty, when scoring was asked for and failed
  bool scoredAt(int step) const {
    return step >= 0 && step < int(stepScores.size()) && !stepScores[size_t(step)].empty();
  }
};

}  // namespace td::render::figure
