// Sensor settings per preset (paper / small / tiny): stitched camera size and LiDAR BEV histogram grid.
#pragma once
#include <string>

namespace td::engine::data {

struct SensorPreset {
  std::string name;
  int cameraWidth = 1024, cameraHeight = 256;  // the stitched, Transfuser-cropped camera (W x H)
  int lidarBins = 256;                         // BEV histogram is lidarBins x lidarBins
  double lidarRange = 32.0;                    // histogram covers [-range, range] m in x and y
  // LiDAR simulation (the world ray-caster): beams x azimuth steps, max range.
  int lidarBeams = 32, lidarAzimuthSteps = 1024;
  double lidarMaxRange = 60.0;
  // The BEV histogram keeps points with z > lidarSplitHeight (NAVSIM transfuser_config
  // lidar_split_height = 0.2 m). A dataset may name its own (dataset.json settings
  // "lidar_split_height_m"): the synthetic world's ground is exactly z = 0 and its kerbs are 0.15 m
  // high, so world v2 datasets use 0.05 m and the road edges reach the LiDAR input.
  double lidarSplitHeight = 0.2;
  double metersPerBin() const { return 2.0 * lidarRange / lidarBins; }
};

// "paper": 1024x256 camera, 256x256 BEV (0.25 m/px); "small": 512x128, 128x128 (0.5 m/px);
// "tiny": 128x32, 64x64 (1 m/px). All BEVs span [-32, 32] m. Throws UsageError on another name.
SensorPreset sensorPreset(const std::string& name);

}  // namespace td::engine::data
