// The TRAINING-SAFE data API: per scene, the model's inputs and targets and nothing else.
// Annotations (agent boxes, lanes, drivable area, route) are not reachable from here by construction:
// TrainingSet parses only ego states and sensor paths from the log files and keeps no Scene/Log
// (see tests/engine/data/test_features.cpp). Evaluation reads annotations through engine/data/dataset.hpp.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/se2.hpp"
#include "engine/data/scene.hpp"
#include "engine/data/skipped_scene.hpp"
#include "engine/data/sensor_preset.hpp"

namespace td::engine::data {

// Stitched front camera, H x W x 3 uint8 RGB, row-major (top row first).
struct CameraTensor {
  int height = 0, width = 0;
  std::vector<uint8_t> rgb;
  uint8_t at(int row, int col, int ch) const { return rgb[(static_cast<size_t>(row) * width + col) * 3 + ch]; }
};

// LiDAR BEV histogram, NAVSIM Transfuser style: points with preset.lidarSplitHeight (NAVSIM 0.2) < z <
// 100 (lidar frame), counted on
// a bins x bins grid over [-range, range]^2, clipped at 5, divided by 5. Layout [x-bin][y-bin]:
// index = xBin * bins + yBin, xBin grows with x (forward), yBin grows with y (left);
// bin i covers [-range + i * cell, -range + (i + 1) * cell).
struct LidarBev {
  int bins = 0;
  double range = 32.0;
  std::vector<float> data;
  float at(int xBin, int yBin) const { return data[static_cast<size_t>(xBin) * bins + yBin]; }
};

// The 8-value Transfuser status: command one-hot (left, forward, right, unknown), vx, vy, ax, ay.
using StatusFeature = std::array<float, 8>;
StatusFeature statusFeature(const EgoState& current);

// One training sample. Poses are relative to the current rear axle (x forward, y left, heading CCW).
struct SceneFeatures {
  std::string token;
  CameraTensor camera;
  LidarBev lidar;
  StatusFeature status{};
  std::array<Pose2, kHistoryFrames> history;      // frames 0..3; history[3] is the identity
  std::array<Pose2, kTargetPoses> target;         // frames 4..11 (0.5 s .. 4.0 s)
  std::array<double, kTargetPoses> targetSpeeds{};  // |v| (m/s) of the ego at each target pose
};

// The pure feature builders (also used by the importer tests and the app).
LidarBev lidarHistogram(const std::vector<float>& xyzi, const SensorPreset& preset);
// hconcat(L0, F0, R0) after applying the Transfuser crop where an image is still in the raw layout,
// then resize (bilinear, cv2.resize default) to the preset's camera size.
CameraTensor stitchCameras(const std::array<CameraTensor, kNumCameras>& images,
                           const std::array<CameraCalibration, kNumCameras>& calib,
                           const SensorPreset& preset);

// Reads a lidar .bin (float32 x, y, z, intensity per point). Throws InputError on a bad size.
std::vector<float> readLidarBin(const std::string& path);
// Decodes a JPEG/PNG to RGB. Throws InputError naming the file when it cannot be decoded.
CameraTensor readImage(const std::string& path);

// Ego-only view of one frame, what the training path is allowed to know.
struct EgoFrame {
  std::string token;
  EgoState ego;
  std::array<std::string, kNumCameras> cameraFiles;  // absolute paths
  std::string lidarFile;                             // absolute path
};

// Training scenes of one split. Built from dataset.json + split file + log files, reading only the
// ego and sensor fields; scenes whose current-frame sensor files are missing or malformed are dropped
// with a warning. load() throws InputError if a sensor file turns out undecodable; tryLoad() warns and
// returns nullopt instead.
class TrainingSet {
 public:
  // split: "train", "val", "test" or "all". preset: "" takes the dataset's own preset.
  // With `unreadableLogs` given, a log whose JSON cannot be read is left out (and its file appended
  // there) instead of throwing: the evaluation reports those scenes and scores the rest.
  static TrainingSet open(const std::string& datasetDir, const std::string& split,
                          const std::string& preset = "", std::vector<std::string>* unreadableLogs = nullptr);
  size_t size() const { return m_scenes.size(); }
  const std::string& token(size_t i) const { return m_scenes.at(i).token; }
  const SensorPreset& preset() const { return m_preset; }
  size_t droppedScenes() const { return m_dropped; }
  // The dropped scenes with the sensor file at fault and its problem.
  const std::vector<SkippedScene>& droppedList() const { return m_droppedList; }
  SceneFeatures load(size_t i) const;
  std::optional<SceneFeatures> tryLoad(size_t i) const;

 private:
  struct Item {
    std::string token;
    std::shared_ptr<const std::vector<EgoFrame>> frames;  // the whole log, ego-only
    std::shared_ptr<const std::array<CameraCalibration, kNumCameras>> cameras;
    int firstFrame = 0;
  };
  SensorPreset m_preset;
  std::vector<Item> m_scenes;
  size_t m_dropped = 0;
  std::vector<SkippedScene> m_droppedList;
};

}  // namespace td::engine::data
