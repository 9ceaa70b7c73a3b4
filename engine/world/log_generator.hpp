// Writes one synthetic log to a dataset folder: simulate, render the 3 cameras (injected renderer),
// ray-cast the LiDAR, then write sensor files and, last, log.json (each through temp + rename).
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "engine/data/sensor_preset.hpp"
#include "engine/world/simulator.hpp"
#include "engine/world/snapshot.hpp"

namespace td::engine::world {

// World v2: traffic lights, sudden braking, cut-ins, gap acceptance, pedestrians who wait or step
// out late, overtaking, several events per log (docs/data-format.md).
constexpr int kWorldVersion = 2;
// The LiDAR histogram split for this world (dataset.json settings "lidar_split_height_m"): the
// ground is exactly z = 0 and kerbs are 0.15 m high, so 0.05 m keeps kerbs and drops the ground.
constexpr double kLidarSplitHeight = 0.05;

struct GenerateOptions {
  data::SensorPreset preset;
  WorldParams world;
  CameraRenderer* renderer = nullptr;  // required: the generator never renders itself
  int jpegQuality = 92;
  std::function<void(int framesDone)> onFrame;  // progress callback
};

struct LogSummary {
  std::string name, scenario;
  int frames = 0, laneChanges = 0;
  std::vector<std::string> sceneTokens;   // NAVSIM-sliced scenes, in order
  std::map<std::string, int> sceneTags;  // tag -> count over this log's scenes
};

// The seed of log `index` in a dataset generated with `datasetSeed`.
uint64_t logSeed(uint64_t datasetSeed, int index);

LogSummary generateLog(const std::string& datasetDir, const std::string& logName, uint64_t seed,
                       const GenerateOptions& options);

// Summary of an already written log (for resuming and statistics).
LogSummary summarizeLog(const data::Log& log);

// Scene tags used in the scenario statistics (turn_left, turn_right, stop, stationary, curve,
// lead_vehicle, pedestrian_ahead, red_light, lane_change, cruise).
std::vector<std::string> sceneTags(const data::Log& log, int firstFrame);

}  // namespace td::engine::world
