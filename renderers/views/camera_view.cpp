// The camera view: stitched image plus projected, clipped, depth-faded trajectories.
#include "renderers/views/camera_view.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace td::render {

namespace data = td::engine::data;

StitchLayout stitchLayout(const std::array<data::CameraCalibration, data::kNumCameras>& cams) {
  StitchLayout L;
  for (int c = 0; c < data::kNumCameras; ++c) {
    StitchedCamera sc;
    sc.calib = cams[size_t(c)];
    sc.width = sc.calib.width;
    sc.height = sc.calib.height;
    if (sc.calib.layout == "raw") {
      // Transfuser crop (navsim transfuser_features.py): l0/r0 [28:-28, 416:-416], f0 [28:-28].
      sc.cropY = 28;
      sc.height -= 56;
      if (c != 1) {
        sc.cropX = 416;
        sc.width -= 832;
      }
    }
    sc.x0 = L.totalWidth;
    L.totalWidth += sc.width;
    L.height = std::max(L.height, sc.height);
    L.cameras.push_back(sc);
  }
  return L;
}

namespace {
// Liang-Barsky clip of a..b against [x0, x1] x [y0, y1]; returns false when nothing is left.
bool clipSegment(Eigen::Vector2d& a, Eigen::Vector2d& b, double& ta, double& tb, double x0,
                 double x1, double y0, double y1) {
  const Eigen::Vector2d d = b - a;
  double t0 = 0, t1 = 1;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - x0, x1 - a.x(), a.y() - y0, y1 - a.y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  const Eigen::Vector2d a0 = a;
  a = a0 + t0 * d;
  b = a0 + t1 * d;
  ta = t0;
  tb = t1;
  return true;
}
}  // namespace

std::vector<ProjectedSegment> projectPolyline(const StitchedCamera& cam,
                                              const std::vector<Eigen::Vector3d>& pts,
                                              double nearPlane) {
  std::vector<ProjectedSegment> out;
  const Eigen::Matrix4d egoToCam = cam.calib.camToEgo.inverse();
  const Eigen::Matrix3d& K = cam.calib.K;
  auto toCam = [&](const Eigen::Vector3d& p) {
    return (egoToCam * p.homogeneous()).head<3>().eval();
  };
  auto project = [&](const Eigen::Vector3d& c) {
    // OpenCV pinhole: u = fx x/z + s y/z + cx, v = fy y/z + cy (integer u, v = pixel centres).
    const double u = K(0, 0) * c.x() / c.z() + K(0, 1) * c.y() / c.z() + K(0, 2);
    const double v = K(1, 1) * c.y() / c.z() + K(1, 2);
    return Eigen::Vector2d(u, v);
  };
  for (size_t i = 1; i < pts.size(); ++i) {
    Eigen::Vector3d a = toCam(pts[i - 1]), b = toCam(pts[i]);
    if (a.z() < nearPlane && b.z() < nearPlane) continue;  // wholly behind the camera
    // Clip in 3D at the near plane first: projecting a point behind the camera flips it.
    if (a.z() < nearPlane) a = a + (b - a) * ((nearPlane - a.z()) / (b.z() - a.z()));
    if (b.z() < nearPlane) b = b + (a - b) * ((nearPlane - b.z()) / (a.z() - b.z()));
    Eigen::Vector2d pa = project(a), pb = project(b);
    // Keep inside this camera's own image (pixel edges at -0.5 and size - 0.5), in cropped coords.
    const double x0 = cam.cropX - 0.5, x1 = cam.cropX + cam.width - 0.5;
    const double y0 = cam.cropY - 0.5, y1 = cam.cropY + cam.height - 0.5;
    double ta = 0, tb = 1;
    if (!clipSegment(pa, pb, ta, tb, x0, x1, y0, y1)) continue;
    // Perspective-correct depth at the clipped ends: 1/z is affine in screen space.
    const double ia = 1.0 / a.z(), ib = 1.0 / b.z();
    ProjectedSegment s;
    s.a = ImVec2(float(pa.x() - cam.cropX + cam.x0), float(pa.y() - cam.cropY));
    s.b = ImVec2(float(pb.x() - cam.cropX + cam.x0), float(pb.y() - cam.cropY));
    s.depthA = float(1.0 / (ia + (ib - ia) * ta));
    s.depthB = float(1.0 / (ia + (ib - ia) * tb));
    out.push_back(s);
  }
  return out;
}

Rect fitImage(const Rect& r, int iw, int ih) {
  if (iw <= 0 || ih <= 0) return r;
  const float sc = std::min(r.w / iw, r.h / ih);
  const float w = iw * sc, h = ih * sc;
  return Rect{std::round(r.x + 0.5f * (r.w - w)), std::round(r.y + 0.5f * (r.h - h)), std::round(w),
              std::round(h)};
}

void drawCameras(ImDrawList& dl, const Rect& r, const CameraView& v, const Style& s) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), s.background);
  const Rect img = fitImage(r, v.imageWidth, v.imageHeight);
  if (v.texture) dl.AddImage(v.texture, img.min(), img.max());
  // Thin separators where the three cameras meet.
  const double sx = v.layout.totalWidth > 0 ? img.w / v.layout.totalWidth : 1.0;
  const double sy = v.layout.height > 0 ? img.h / v.layout.height : 1.0;
  for (size_t c = 1; c < v.layout.cameras.size(); ++c) {
    const float x = float(img.x + v.layout.cameras[c].x0 * sx);
    dl.AddLine({x, img.y}, {x, img.y + img.h}, withAlpha(s.background, 160), 1.0f);
  }
  dl.PushClipRect(img.min(), img.max(), true);
  std::vector<LegendEntry> legend;
  for (const auto& ct : v.trajectories) {
    std::vector<Eigen::Vector3d> pts{{0.0, 0.0, double(v.groundZ)}};
    for (int i = 0; i < ct.traj.size(); ++i)
      pts.emplace_back(ct.traj.poses[3 * i], ct.traj.poses[3 * i + 1], v.groundZ);
    for (const auto& cam : v.layout.cameras)
      for (const auto& seg : projectPolyline(cam, pts)) {
        // Fade with depth (the mean of both ends) down to 25 % so far waypoints do not dominate.
        const float d = 0.5f * (seg.depthA + seg.depthB);
        const float a = std::clamp(1.0f - 0.75f * d / std::max(v.fadeDistance, 1.0f), 0.25f, 1.0f);
        const ImVec2 pa{float(img.x + (seg.a.x + 0.5) * sx), float(img.y + (seg.a.y + 0.5) * sy)};
        const ImVec2 pb{float(img.x + (seg.b.x + 0.5) * sx), float(img.y + (seg.b.y + 0.5) * sy)};
        const unsigned alpha = unsigned(((ct.color >> IM_COL32_A_SHIFT) & 0xFF) * a);
        dl.AddLine(pa, pb, withAlpha(ct.color, alpha), ct.width);
      }
    if (!ct.label.empty()) legend.push_back({ct.color, ct.label});
  }
  dl.PopClipRect();
  if (v.showLegend) drawLegend(dl, s, img, legend);
  if (!v.title.empty()) drawTitle(dl, s, r, v.title);
  dl.PopClipRect();
}

}  // namespace td::render
