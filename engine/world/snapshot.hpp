// What the world hands the sensor renderers: a frame's static + dynamic geometry as simple primitives
// (global frame, metres, z up), and the camera model. The engine never renders; renderers/ does.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "engine/core/se2.hpp"

namespace td::engine::world {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

// A flat polygon lying on the ground (road surface, sidewalk, grass). Higher `layer` draws on top.
struct GroundPolygon {
  std::vector<Eigen::Vector2d> points;  // counter-clockwise, global frame
  Rgb color;
  int layer = 0;
};

// A painted line on the ground (lane markings, stop lines); dashed when dashLength > 0.
struct GroundLine {
  std::vector<Eigen::Vector2d> points;
  double width = 0.15;
  Rgb color{240, 240, 240};
  double dashLength = 0.0;  // 0: solid
  double gapLength = 0.0;
  int layer = 10;
};

// kLamp: a lit signal lamp, drawn self-luminous (no shading) by the sensor renderer.
enum class BoxKind { kVehicle, kPedestrian, kBicycle, kBuilding, kBarrier, kCone, kCurb, kOther, kLamp };

// An oriented box: pose is the centre of its footprint; it spans z in [z0, z0 + height].
struct Box {
  Pose2 pose;
  double length = 1.0, width = 1.0, height = 1.0, z0 = 0.0;
  Rgb color;
  BoxKind kind = BoxKind::kOther;
  float lidarIntensity = 0.5f;  // what the LiDAR reports for this surface, in [0, 1]
};

// A vertical cylinder (pole, tree trunk, pedestrian body when boxes look wrong).
struct Cylinder {
  Eigen::Vector2d center{0, 0};
  double radius = 0.2, height = 3.0, z0 = 0.0;
  Rgb color;
  float lidarIntensity = 0.3f;
};

// A sphere (tree crown).
struct Sphere {
  Eigen::Vector3d center{0, 0, 0};
  double radius = 1.0;
  Rgb color;
  float lidarIntensity = 0.2f;
};

struct WorldSnapshot {
  std::vector<GroundPolygon> ground;
  std::vector<GroundLine> lines;
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  std::vector<Sphere> spheres;
  Rgb groundColor{96, 110, 80};  // the infinite ground plane under everything
  Rgb skyTop{90, 140, 210}, skyHorizon{200, 215, 230};
};

// A pinhole camera. Camera frame is OpenCV's: x right, y down, z forward.
// camToEgo maps camera-frame points into the ego (rear-axle) frame: x forward, y left, z up.
struct CameraModel {
  std::string name;  // CAM_L0, CAM_F0, CAM_R0 (NAVSIM names)
  int width = 1920, height = 1080;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d camToEgo = Eigen::Matrix4d::Identity();
};

struct CameraImage {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // row-major, top row first, 3 bytes per pixel
  std::vector<float> depth;  // metres along the camera z axis; +inf where nothing was hit (sky)
};

// Implemented in renderers/ (OpenGL through OSMesa); injected into the generator by the app.
class CameraRenderer {
 public:
  virtual ~CameraRenderer() = default;
  // egoPose: the ego rear axle in the global frame (z = 0 ground plane).
  virtual CameraImage render(const WorldSnapshot& world, const Pose2& egoPose,
                             const CameraModel& camera) = 0;
};

}  // namespace td::engine::world
