// Camera calibration (raw NAVSIM-like and crop-scaled) and the sector-binned LiDAR ray caster.
#include "engine/world/sensors.hpp"

#include <algorithm>
#include <cmath>

namespace td::engine::world {
namespace {

Eigen::Matrix4d camToEgoFor(double yaw, const Eigen::Vector3d& t) {
  // Columns: camera x (right), y (down), z (forward) expressed in the ego frame.
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0);
  m.block<3, 1>(0, 1) = Eigen::Vector3d(0, 0, -1);
  m.block<3, 1>(0, 2) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
  m.block<3, 1>(0, 3) = t;
  return m;
}

constexpr double kYaw = 55.0 * kPi / 180.0;

}  // namespace

std::array<CameraModel, data::kNumCameras> rawNavsimCameras() {
  std::array<CameraModel, data::kNumCameras> cams;
  const double yaws[3] = {kYaw, 0.0, -kYaw};
  const Eigen::Vector3d pos[3] = {{1.5, 0.45, 1.55}, {1.6, 0.0, 1.55}, {1.5, -0.45, 1.55}};
  for (size_t i = 0; i < 3; ++i) {
    cams[i].name = data::kCameraNames[i];
    cams[i].width = kRawWidth, cams[i].height = kRawHeight;
    cams[i].K << kRawFocal, 0, kRawWidth / 2.0, 0, kRawFocal, kRawHeight / 2.0, 0, 0, 1;
    cams[i].camToEgo = camToEgoFor(yaws[i], pos[i]);
  }
  return cams;
}

std::array<CameraModel, data::kNumCameras> presetCameras(const data::SensorPreset& preset) {
  auto cams = rawNavsimCameras();
  const double s = preset.cameraWidth / 4096.0;
  for (size_t i = 0; i < 3; ++i) {
    const int cropX = i == 1 ? 0 : 416, cropY = 28;
    const int cw = kRawWidth - 2 * cropX, ch = kRawHeight - 2 * cropY;
    auto& c = cams[i];
    c.width = static_cast<int>(std::lround(cw * s));
    c.height = static_cast<int>(std::lround(ch * s));
    // Scale by the exact integer ratio per axis so pixels stay consistent with the stored size.
    const double sx = static_cast<double>(c.width) / cw, sy = static_cast<double>(c.height) / ch;
    c.K(0, 0) *= sx, c.K(1, 1) *= sy;
    c.K(0, 2) = (c.K(0, 2) - cropX + 0.5) * sx - 0.5;  // pixel-centre convention under scaling
    c.K(1, 2) = (c.K(1, 2) - cropY + 0.5) * sy - 0.5;
  }
  return cams;
}

data::CameraCalibration calibrationOf(const CameraModel& cam, const std::string& layout) {
  data::CameraCalibration c;
  c.name = cam.name, c.width = cam.width, c.height = cam.height, c.K = cam.K, c.camToEgo = cam.camToEgo;
  c.layout = layout;
  return c;
}

bool projectToPixel(const CameraModel& cam, const Eigen::Vector3d& egoPoint, Eigen::Vector2d& pixel) {
  // camToEgo is rigid: its inverse is [R^T, -R^T t].
  const Eigen::Matrix3d R = cam.camToEgo.block<3, 3>(0, 0);
  const Eigen::Vector3d pc = R.transpose() * (egoPoint - cam.camToEgo.block<3, 1>(0, 3));
  if (pc.z() <= 1e-6) return false;
  const Eigen::Vector3d uv = cam.K * (pc / pc.z());
  pixel = uv.head<2>();
  return true;
}

LidarConfig LidarConfig::fromPreset(const data::SensorPreset& p) {
  LidarConfig c;
  c.beams = p.lidarBeams, c.azimuthSteps = p.lidarAzimuthSteps, c.maxRange = p.lidarMaxRange;
  return c;
}

namespace {

struct Prim {
  int kind;  // 0 box, 1 cylinder, 2 sphere
  size_t index;
};

// Ray vs box in the box's local frame (slabs). Returns the entry distance or +inf.
double hitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& b, const Pose2& egoFromBox) {
  const double c = std::cos(egoFromBox.heading), s = std::sin(egoFromBox.heading);
  const Eigen::Vector3d lo(c * (o.x() - egoFromBox.x) + s * (o.y() - egoFromBox.y),
                           -s * (o.x() - egoFromBox.x) + c * (o.y() - egoFromBox.y), o.z());
  const Eigen::Vector3d ld(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  const double mins[3] = {-b.length / 2, -b.width / 2, b.z0}, maxs[3] = {b.length / 2, b.width / 2, b.z0 + b.height};
  double t0 = 0, t1 = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(ld[a]) < 1e-12) {
      if (lo[a] < mins[a] || lo[a] > maxs[a]) return INFINITY;
      continue;
    }
    double ta = (mins[a] - lo[a]) / ld[a], tb = (maxs[a] - lo[a]) / ld[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
    if (t0 > t1) return INFINITY;
  }
  return t0 > 1e-6 ? t0 : INFINITY;
}

double hitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector2d& c, const Cylinder& cy) {
  const double ox = o.x() - c.x(), oy = o.y() - c.y();
  const double A = d.x() * d.x() + d.y() * d.y(), B = 2 * (ox * d.x() + oy * d.y()), C = ox * ox + oy * oy - cy.radius * cy.radius;
  if (A < 1e-12) return INFINITY;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return INFINITY;
  const double t = (-B - std::sqrt(disc)) / (2 * A);
  if (t <= 1e-6) return INFINITY;
  const double z = o.z() + t * d.z();
  return (z >= cy.z0 && z <= cy.z0 + cy.height) ? t : INFINITY;
}

double hitSphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d oc = o - c;
  const double B = oc.dot(d), C = oc.squaredNorm() - r * r, disc = B * B - C;
  if (disc < 0) return INFINITY;
  const double t = -B - std::sqrt(disc);
  return t > 1e-6 ? t : INFINITY;
}

}  // namespace

std::vector<float> castLidar(const WorldSnapshot& world, const Pose2& egoPose, const LidarConfig& cfg) {
  // Everything is moved into the ego frame once; primitives are binned by the azimuth sector they
  // cover so each ray only tests the few that can be in its direction.
  const int nAz = cfg.azimuthSteps;
  std::vector<std::vector<Prim>> bins(static_cast<size_t>(nAz));
  std::vector<Pose2> boxPose(world.boxes.size());
  std::vector<Eigen::Vector2d> cylC(world.cylinders.size());
  std::vector<Eigen::Vector3d> sphC(world.spheres.size());
  const Eigen::Vector2d m2 = cfg.mount.head<2>();
  auto insert = [&](const Eigen::Vector2d& c, double radius, Prim p) {
    const Eigen::Vector2d rel = c - m2;
    const double dist = rel.norm();
    if (dist - radius > cfg.maxRange) return;
    if (dist <= radius + 1e-9) {
      for (auto& b : bins) b.push_back(p);
      return;
    }
    const double mid = std::atan2(rel.y(), rel.x()), half = std::asin(std::min(1.0, radius / dist));
    const double binW = 2 * kPi / nAz;
    const int i0 = static_cast<int>(std::floor((mid - half) / binW)), i1 = static_cast<int>(std::floor((mid + half) / binW));
    for (int i = i0; i <= i1; ++i) bins[static_cast<size_t>(((i % nAz) + nAz) % nAz)].push_back(p);
  };
  for (size_t i = 0; i < world.boxes.size(); ++i) {
    const auto& b = world.boxes[i];
    boxPose[i] = egoPose.relative(b.pose);
    insert(boxPose[i].position(), 0.5 * std::hypot(b.length, b.width), {0, i});
  }
  for (size_t i = 0; i < world.cylinders.size(); ++i) {
    cylC[i] = egoPose.applyInverse(world.cylinders[i].center);
    insert(cylC[i], world.cylinders[i].radius, {1, i});
  }
  for (size_t i = 0; i < world.spheres.size(); ++i) {
    const auto& s = world.spheres[i];
    const Eigen::Vector2d c2 = egoPose.applyInverse(s.center.head<2>());
    sphC[i] = Eigen::Vector3d(c2.x(), c2.y(), s.center.z());
    insert(c2, s.radius, {2, i});
  }
  std::vector<float> out;
  out.reserve(static_cast<size_t>(nAz) * cfg.beams * 4 / 2);
  for (int ia = 0; ia < nAz; ++ia) {
    // Ray azimuths sit at bin centres, so a ray only needs its own bin.
    const double az = (ia + 0.5) * 2 * kPi / nAz;
    for (int ib = 0; ib < cfg.beams; ++ib) {
      const double el = (cfg.beams == 1 ? cfg.minElevationDeg
                                        : cfg.minElevationDeg + (cfg.maxElevationDeg - cfg.minElevationDeg) * ib / (cfg.beams - 1)) *
                        kPi / 180.0;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      double best = cfg.maxRange;
      float intensity = 0;
      if (d.z() < -1e-9) {
        const double t = -cfg.mount.z() / d.z();
        if (t < best) best = t, intensity = 0.08f;
      }
      for (const Prim& p : bins[static_cast<size_t>(ia)]) {
        double t = INFINITY;
        float in = 0;
        if (p.kind == 0) t = hitBox(cfg.mount, d, world.boxes[p.index], boxPose[p.index]), in = world.boxes[p.index].lidarIntensity;
        else if (p.kind == 1) t = hitCylinder(cfg.mount, d, cylC[p.index], world.cylinders[p.index]), in = world.cylinders[p.index].lidarIntensity;
        else t = hitSphere(cfg.mount, d, sphC[p.index], world.spheres[p.index].radius), in = world.spheres[p.index].lidarIntensity;
        if (t < best) best = t, intensity = in;
      }
      if (best >= cfg.maxRange) continue;
      const Eigen::Vector3d hit = cfg.mount + best * d;
      out.push_back(static_cast<float>(hit.x()));
      out.push_back(static_cast<float>(hit.y()));
      out.push_back(static_cast<float>(hit.z()));
      out.push_back(intensity);
    }
  }
  return out;
}

}  // namespace td::engine::world
