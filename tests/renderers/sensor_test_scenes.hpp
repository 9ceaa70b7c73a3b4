// Scenes and cameras shared by the sensor renderer tests and benchmark.
#pragma once
#include <Eigen/Geometry>
#include <cmath>

#include "engine/core/rng.hpp"
#include "engine/world/snapshot.hpp"

namespace td::render::test {

using namespace td::engine::world;

// A level camera at ego (1.5, 0, height) looking along ego +x, rotated by `yaw` (left positive) and
// pitched down by `pitch`. Camera frame is OpenCV's: x right, y down, z forward.
inline CameraModel levelCamera(int w, int h, double fx, double fy, double cx, double cy,
                               double height = 1.6, double yaw = 0.0, double pitch = 0.0) {
  CameraModel c;
  c.name = "CAM_TEST";
  c.width = w;
  c.height = h;
  c.K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  // Columns: the camera axes expressed in the ego frame (x fwd, y left, z up) for a level camera.
  Eigen::Matrix3d base;
  base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d yawR = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Pitch down = rotation about the camera x axis (right) by -pitch in the camera frame.
  const Eigen::Matrix3d pitchR =
      Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
  c.camToEgo.setIdentity();
  c.camToEgo.block<3, 3>(0, 0) = yawR * base * pitchR;
  c.camToEgo.block<3, 1>(0, 3) = Eigen::Vector3d(1.5, 0, height);
  return c;
}

// A benchmark-sized street: ~200 ground polygons, ~100 lines, ~40 boxes, some poles and trees.
inline WorldSnapshot busyStreet(uint64_t seed) {
  td::engine::Rng rng(seed);
  WorldSnapshot w;
  // 20 road segments of 10 polygons each (asphalt, sidewalks, verges, a notched patch, 4 patches).
  for (int seg = 0; seg < 20; ++seg) {
    const double x0 = -40.0 + seg * 10.0, x1 = x0 + 10.0;
    auto rect = [&](double ya, double yb, Rgb c, int layer) {
      w.ground.push_back({{{x0, ya}, {x1, ya}, {x1, yb}, {x0, yb}}, c, layer});
    };
    rect(-7, 7, {70, 70, 75}, 1);
    rect(7, 10, {150, 150, 145}, 2);
    rect(-10, -7, {150, 150, 145}, 2);
    rect(10, 14, {80, 120, 60}, 0);
    rect(-14, -10, {80, 120, 60}, 0);
    // A notched (non-convex) patch of paint or repair per segment.
    w.ground.push_back({{{x0 + 1, -3},
                         {x0 + 4, -3},
                         {x0 + 4, 3},
                         {x0 + 3, 3},
                         {x0 + 3, -1},
                         {x0 + 2, -1},
                         {x0 + 2, 3},
                         {x0 + 1, 3}},
                        {90, 90, 95},
                        3});
    for (int k = 0; k < 4; ++k) {
      const double px = x0 + rng.uniform(0.0, 9.0), py = rng.uniform(-6.0, 6.0);
      w.ground.push_back(
          {{{px, py}, {px + 0.8, py}, {px + 0.8, py + 0.5}, {px, py + 0.5}}, {60, 60, 64}, 3});
    }
    // Five lines per segment: centre dashes, two lane lines, two edge lines.
    w.lines.push_back({{{x0, 0}, {x1, 0}}, 0.15, {240, 240, 240}, 3.0, 6.0, 10});
    w.lines.push_back({{{x0, 3.5}, {x1, 3.5}}, 0.12, {240, 240, 240}, 2.0, 4.0, 10});
    w.lines.push_back({{{x0, -3.5}, {x1, -3.5}}, 0.12, {240, 240, 240}, 2.0, 4.0, 10});
    w.lines.push_back({{{x0, 6.8}, {x1, 6.8}}, 0.2, {230, 210, 60}, 0, 0, 10});
    w.lines.push_back({{{x0, -6.8}, {x1, -6.8}}, 0.2, {230, 210, 60}, 0, 0, 10});
  }
  for (int i = 0; i < 24; ++i) {  // vehicles
    Box b;
    b.pose = {rng.uniform(-30.0, 150.0), (i % 4 - 1.5) * 3.5, rng.uniform(-0.1, 0.1)};
    b.length = 4.5, b.width = 1.9, b.height = 1.5;
    b.color = {uint8_t(rng.uniformInt(40, 220)), uint8_t(rng.uniformInt(40, 220)),
               uint8_t(rng.uniformInt(40, 220))};
    b.kind = BoxKind::kVehicle;
    w.boxes.push_back(b);
  }
  for (int i = 0; i < 16; ++i) {  // buildings
    Box b;
    b.pose = {-40.0 + i * 12.5, (i % 2 ? 1 : -1) * 22.0, 0.0};
    b.length = 10, b.width = 12, b.height = rng.uniform(6.0, 25.0);
    b.color = {180, 170, 150};
    b.kind = BoxKind::kBuilding;
    w.boxes.push_back(b);
  }
  for (int i = 0; i < 20; ++i) {
    const double x = -40.0 + i * 10.0, y = (i % 2 ? 1 : -1) * 9.0;
    w.cylinders.push_back({{x, y}, 0.15, 5.0, 0.0, {90, 90, 90}, 0.3f});
    w.cylinders.push_back({{x + 5, y * 1.3}, 0.25, 2.5, 0.0, {100, 70, 40}, 0.3f});
    w.spheres.push_back({{x + 5, y * 1.3, 3.5}, 1.6, {50, 120, 50}, 0.2f});
  }
  return w;
}

}  // namespace td::render::test
