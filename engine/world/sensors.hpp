// NAVSIM-like front cameras (raw and Transfuser-crop-scaled intrinsics) and the ray-cast LiDAR.
#pragma once
#include <Eigen/Core>
#include <array>
#include <vector>

#include "engine/data/scene.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/world/snapshot.hpp"

namespace td::engine::world {

// NAVSIM-like raw cameras: 1920x1080, f = 1545 px, principal point at the centre, mounted 1.55 m high
// near the front (x = 1.6 m from the rear axle); CAM_L0 / CAM_R0 yawed +55 / -55 degrees.
constexpr int kRawWidth = 1920, kRawHeight = 1080;
constexpr double kRawFocal = 1545.0;
std::array<CameraModel, data::kNumCameras> rawNavsimCameras();

// The cameras we actually render: each raw camera restricted to its Transfuser crop window
// (l0/r0[28:-28, 416:-416], f0[28:-28]) and scaled by s = preset.cameraWidth / 4096, so that
// hconcat(L0, F0, R0) is exactly the preset's stitched size (1024x256 for paper: 272 + 480 + 272).
// Intrinsics: f' = s f, cx' = s (cx - cropLeft), cy' = s (cy - 28).
std::array<CameraModel, data::kNumCameras> presetCameras(const data::SensorPreset& preset);

data::CameraCalibration calibrationOf(const CameraModel& cam, const std::string& layout);

// Projects an ego-frame point; returns false when it is behind the camera.
bool projectToPixel(const CameraModel& cam, const Eigen::Vector3d& egoPoint, Eigen::Vector2d& pixel);

struct LidarConfig {
  int beams = 32, azimuthSteps = 1024;
  double minElevationDeg = -25.0, maxElevationDeg = 10.0;
  double maxRange = 60.0;
  Eigen::Vector3d mount{0.0, 0.0, 1.9};  // in the ego frame (rear axle on the ground)
  static LidarConfig fromPreset(const data::SensorPreset& p);
};

// Ray-casts a spinning LiDAR against the snapshot's boxes, cylinders, spheres and the ground plane.
// Points are returned in the LiDAR frame = the ego frame (x forward, y left, z up from the ground;
// log lidar_to_ego = identity), as float32 x, y, z, intensity.
std::vector<float> castLidar(const WorldSnapshot& world, const Pose2& egoPose, const LidarConfig& config);

}  // namespace td::engine::world
