// The fixed tiny scene shared by the view tests and the figure benchmark: a hand-built stitched
// camera, calibration, LiDAR histogram and target for a `tiny` model config (the view tests plan it
// with the trained tiny test checkpoint, the benchmark with a random-init model).
#pragma once
#include <Eigen/Geometry>
#include <cmath>

#include "engine/model/config.hpp"
#include "studio/scene_service.hpp"

namespace td::render::testscene {

// Camera `index` (0 = L0, 1 = F0, 2 = R0) of a 3 x (w x h) rig at 1.5 m height, yawed by +60/0/-60
// degrees, OpenCV axes (x right, y down, z forward), focal f px, principal point at the centre.
inline td::engine::data::CameraCalibration testCamera(int index, int w, int h, double f) {
  td::engine::data::CameraCalibration c;
  c.name = td::engine::data::kCameraNames[size_t(index)];
  c.width = w;
  c.height = h;
  c.K << f, 0, 0.5 * w - 0.5, 0, f, 0.5 * h - 0.5, 0, 0, 1;
  const double yaw = (1 - index) * M_PI / 3.0;
  Eigen::Matrix3d camAxesInEgo;  // columns: camera x, y, z in ego coordinates (yaw 0)
  camAxesInEgo << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * camAxesInEgo;
  c.camToEgo.setIdentity();
  c.camToEgo.topLeftCorner<3, 3>() = R;
  c.camToEgo.block<3, 1>(0, 3) = Eigen::Vector3d(1.5, 0, 1.5);
  c.layout = "transfuser_crop";
  return c;
}

inline td::studio::LoadedScene testScene(const td::engine::model::ModelConfig& cfg) {
  td::studio::LoadedScene s;
  s.token = "00000000deadbeef";
  const int W = cfg.camWidth, H = cfg.camHeight, w = W / 3;
  for (int c = 0; c < 3; ++c) s.calibration[size_t(c)] = testCamera(c, w, H, 0.5 * w);
  // Stitched camera: sky gradient above the horizon row, grey road below with a lighter centre.
  s.camera.width = W;
  s.camera.height = H;
  s.camera.channels = 3;
  s.camera.pixels.resize(size_t(W) * H * 3);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      uint8_t* p = &s.camera.pixels[(size_t(y) * W + x) * 3];
      if (y < H / 2) {
        p[0] = uint8_t(90 + y * 2), p[1] = uint8_t(140 + y), p[2] = 210;
      } else {
        const int g = 70 + ((x % w) > w / 3 && (x % w) < 2 * w / 3 ? 30 : 0);
        p[0] = p[1] = p[2] = uint8_t(g);
      }
    }
  // LiDAR: two walls along the road at y = +-8 m and a box-shaped car 20 m ahead.
  s.lidarBins = cfg.lidarSize;
  s.lidarRange = float(cfg.lidarRange);
  s.lidar.assign(size_t(s.lidarBins) * s.lidarBins, 0.0f);
  const float cell = 2 * s.lidarRange / s.lidarBins;
  auto put = [&](float x, float y, float v) {
    const int i = int(std::floor((x + s.lidarRange) / cell)),
              j = int(std::floor((y + s.lidarRange) / cell));
    if (i >= 0 && j >= 0 && i < s.lidarBins && j < s.lidarBins)
      s.lidar[size_t(i) * s.lidarBins + j] = v;
  };
  for (float x = -30; x < 30; x += cell) put(x, 8.0f, 0.8f), put(x, -8.0f, 0.8f);
  for (float x = 18; x < 22; x += cell)
    for (float y = 1; y < 3; y += cell) put(x, y, 0.6f);
  // Target: gentle left curve at 6 m/s.
  for (int i = 1; i <= 8; ++i) {
    const float t = 0.5f * i, x = 6.0f * t, y = 0.08f * x * x / 4.0f;
    s.target.poses.insert(s.target.poses.end(), {x, y, std::atan(0.04f * x)});
    s.targetSpeeds.push_back(6.0f);
  }
  s.annotations.agents.push_back({20.0f, 2.0f, 0.0f, 4.5f, 1.9f});
  s.annotations.lanes.push_back({{-30, 0}, {40, 0}});
  s.annotations.lanes.push_back({{-30, 3.5f}, {40, 3.5f}});
  s.annotations.drivable.push_back({{-30, -5}, {40, -5}, {40, 7}, {-30, 7}});
  s.input.camWidth = W;
  s.input.camHeight = H;
  s.input.cameraRgb = s.camera.pixels;
  s.input.lidarSize = s.lidarBins;
  s.input.lidarBev = s.lidar;
  s.input.status = {0, 1, 0, 0, 6.0f, 0, 0, 0};
  return s;
}

}  // namespace td::render::testscene
