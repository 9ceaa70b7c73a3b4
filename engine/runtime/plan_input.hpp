// Builds the planner's input from the training-safe scene features (engine/data/features.hpp).
#pragma once
#include "engine/data/features.hpp"
#include "engine/runtime/planner.hpp"

namespace td::engine::runtime {

inline PlanInput planInputFrom(const data::SceneFeatures& f) {
  PlanInput in;
  in.camWidth = f.camera.width;
  in.camHeight = f.camera.height;
  in.cameraRgb = f.camera.rgb;
  in.lidarSize = f.lidar.bins;
  in.lidarBev = f.lidar.data;
  in.status = f.status;
  return in;
}

}  // namespace td::engine::runtime
