// Sensor tests: LiDAR hit distances on a known box / the ground, camera intrinsics and projection.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "engine/data/features.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/world/log_generator.hpp"
#include "engine/world/simulator.hpp"
#include "engine/world/sensors.hpp"

using namespace td::engine;
using namespace td::engine::world;

namespace {
LidarConfig oneBeam(double elevationDeg) {
  LidarConfig c;
  c.beams = 1, c.azimuthSteps = 360, c.minElevationDeg = c.maxElevationDeg = elevationDeg;
  c.maxRange = 60, c.mount = Eigen::Vector3d(0, 0, 1.0);
  return c;
}
}  // namespace

TEST(Lidar, HitsKnownBoxFace) {
  WorldSnapshot w;
  Box b;
  // 2 m long box centred 10 m ahead of an ego at (5, 3) heading 90 deg: front face 9 m from the sensor.
  b.pose = Pose2(5, 13, kPi / 2), b.length = 2, b.width = 4, b.height = 3, b.lidarIntensity = 0.7f;
  w.boxes.push_back(b);
  const Pose2 ego(5, 3, kPi / 2);
  auto cfg = oneBeam(0.0);
  const auto pts = castLidar(w, ego, cfg);
  // The ray at azimuth bin 0 centre (0.5 deg) hits the face x = 9 at range 9 / cos(0.5 deg).
  bool found = false;
  for (size_t i = 0; i < pts.size(); i += 4) {
    const double az = std::atan2(pts[i + 1], pts[i]);
    if (std::abs(az - 0.5 * kPi / 180) < 1e-6) {
      found = true;
      EXPECT_NEAR(pts[i], 9.0, 1e-4);
      EXPECT_NEAR(std::hypot(pts[i], pts[i + 1]), 9.0 / std::cos(0.5 * kPi / 180), 1e-4);
      EXPECT_NEAR(pts[i + 2], 1.0, 1e-6);
      EXPECT_FLOAT_EQ(pts[i + 3], 0.7f);
    }
  }
  EXPECT_TRUE(found);
  // The face spans y in [-2, 2] at x = 9: atan(2/9) = 12.53 deg, so the rays at 0.5, 1.5, ..., 12.5 deg
  // and their mirror images hit: 2 x 13 = 26 rays.
  EXPECT_EQ(pts.size() / 4, 26u);
}

TEST(Lidar, GroundRangeAndMaxRange) {
  WorldSnapshot w;
  auto cfg = oneBeam(-10.0);
  const auto pts = castLidar(w, Pose2(0, 0, 0), cfg);
  ASSERT_EQ(pts.size() / 4, 360u);
  // Sensor 1 m high, beam 10 deg down: ground hit at 1 / tan(10 deg) = 5.671 m horizontally.
  EXPECT_NEAR(std::hypot(pts[0], pts[1]), 1.0 / std::tan(10 * kPi / 180), 1e-4);
  EXPECT_NEAR(pts[2], 0.0, 1e-6);
  cfg.maxRange = 5.0;  // now the ground is out of range: no points
  EXPECT_TRUE(castLidar(w, Pose2(0, 0, 0), cfg).empty());
}

TEST(Lidar, NearestSurfaceWins) {
  WorldSnapshot w;
  Cylinder pole;
  pole.center = {5, 0}, pole.radius = 0.5, pole.height = 5;
  w.cylinders.push_back(pole);
  Box wall;
  wall.pose = Pose2(20, 0, 0), wall.length = 1, wall.width = 40, wall.height = 5;
  w.boxes.push_back(wall);
  auto cfg = oneBeam(0.0);
  cfg.azimuthSteps = 3600;
  const auto pts = castLidar(w, Pose2(0, 0, 0), cfg);
  // Ray at 0.05 deg passes 5 m * tan(0.05 deg) = 4 mm from the pole axis: hits at ~4.5 m.
  EXPECT_NEAR(pts[0], 4.5, 1e-3);
}

TEST(Cameras, PresetSizesStitchToPreset) {
  for (const char* name : {"paper", "small", "tiny"}) {
    const auto p = data::sensorPreset(name);
    const auto cams = presetCameras(p);
    EXPECT_EQ(cams[0].width + cams[1].width + cams[2].width, p.cameraWidth) << name;
    for (const auto& c : cams) EXPECT_EQ(c.height, p.cameraHeight) << name;
  }
  const auto paper = presetCameras(data::sensorPreset("paper"));
  EXPECT_EQ(paper[0].width, 272);  // (1920 - 832) / 4
  EXPECT_EQ(paper[1].width, 480);  // 1920 / 4
  EXPECT_NEAR(paper[1].K(0, 0), 1545.0 / 4, 1e-9);
  EXPECT_NEAR(paper[1].K(0, 2), (960 + 0.5) / 4 - 0.5, 1e-9);
  EXPECT_NEAR(paper[1].K(1, 2), (540 - 28 + 0.5) / 4 - 0.5, 1e-9);
}

TEST(Cameras, KnownPointLandsOnItsPixel) {
  const auto raw = rawNavsimCameras();
  Eigen::Vector2d px;
  // CAM_F0 at (1.6, 0, 1.55) looking forward: a point 10 m ahead, 1 m left, 0.5 m lower than the
  // camera -> u = 960 - 1545 * 1 / 10 = 805.5, v = 540 + 1545 * 0.5 / 10 = 617.25.
  ASSERT_TRUE(projectToPixel(raw[1], {11.6, 1.0, 1.05}, px));
  EXPECT_NEAR(px.x(), 805.5, 1e-9);
  EXPECT_NEAR(px.y(), 617.25, 1e-9);
  // Along CAM_L0's optical axis (yaw +55 deg): the principal point.
  const double yaw = 55 * kPi / 180;
  ASSERT_TRUE(projectToPixel(raw[0], {1.5 + 20 * std::cos(yaw), 0.45 + 20 * std::sin(yaw), 1.55}, px));
  EXPECT_NEAR(px.x(), 960, 1e-9);
  EXPECT_NEAR(px.y(), 540, 1e-9);
  EXPECT_FALSE(projectToPixel(raw[1], {-5, 0, 1.5}, px));  // behind
  // The crop-scaled camera sees the same point at the crop-shifted, scaled pixel.
  const auto tiny = presetCameras(data::sensorPreset("tiny"));
  ASSERT_TRUE(projectToPixel(tiny[1], {11.6, 1.0, 1.05}, px));
  EXPECT_NEAR(px.x(), (805.5 + 0.5) / 32 - 0.5, 1e-9);
  EXPECT_NEAR(px.y(), (617.25 - 28 + 0.5) / 32 - 0.5, 1e-9);
}

// The road edge reaches the LiDAR input: on a generated road the ray-cast kerbs (0.15 m) fill
// BEV cells along both kerb lines with the world's split height, and none with NAVSIM's 0.2 m.
TEST(Lidar, KerbsReachTheHistogram) {
  WorldParams p;
  p.duration = 7;
  const auto sim = simulateLog(p, Scenario::kCurve, 3, "kerb");
  WorldSnapshot road = sim.net.scenery;
  // Only the kerbs: the test is about the road edge, not the buildings behind it.
  road.boxes.erase(std::remove_if(road.boxes.begin(), road.boxes.end(),
                                  [](const Box& b) { return b.kind != BoxKind::kCurb; }),
                   road.boxes.end());
  road.cylinders.clear(), road.spheres.clear();
  const Pose2 ego = sim.log.frames.front().ego.pose;
  const auto pts = castLidar(road, ego, LidarConfig::fromPreset(data::sensorPreset("small")));
  data::SensorPreset preset = data::sensorPreset("small");
  auto kerbCells = [&](double split) {
    preset.lidarSplitHeight = split;
    const auto bev = data::lidarHistogram(pts, preset);
    int n = 0;
    for (float v : bev.data) n += v > 0;
    return n;
  };
  EXPECT_EQ(kerbCells(0.2), 0);
  // Both kerbs, ~10-25 m each side within the beams' reach at 0.5 m cells.
  EXPECT_GT(kerbCells(kLidarSplitHeight), 30);
  // The bare ground never counts.
  WorldSnapshot flat;
  const auto ground = castLidar(flat, ego, LidarConfig::fromPreset(data::sensorPreset("small")));
  EXPECT_FALSE(ground.empty());
  preset.lidarSplitHeight = kLidarSplitHeight;
  for (float v : data::lidarHistogram(ground, preset).data) ASSERT_EQ(v, 0.0f);
}
