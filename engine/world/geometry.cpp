// Polyline arc-length queries, point-in-polygon, oriented box overlap.
#include "engine/world/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace td::engine::world {

Polyline::Polyline(std::vector<Vec2> points) : m_pts(std::move(points)) {
  const size_t n = m_pts.size();
  m_cum.assign(n, 0.0);
  for (size_t i = 1; i < n; ++i) m_cum[i] = m_cum[i - 1] + (m_pts[i] - m_pts[i - 1]).norm();
  if (n < 2) return;
  std::vector<double> segH(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    const Vec2 d = m_pts[i + 1] - m_pts[i];
    segH[i] = std::atan2(d.y(), d.x());
  }
  m_vertexHeading.assign(n, 0.0);
  m_vertexHeading[0] = segH[0];
  m_vertexHeading[n - 1] = segH[n - 2];
  for (size_t i = 1; i + 1 < n; ++i) m_vertexHeading[i] = wrapAngle(segH[i - 1] + 0.5 * wrapAngle(segH[i] - segH[i - 1]));
  m_vertexCurvature.assign(n, 0.0);
  for (size_t i = 1; i + 1 < n; ++i) {
    const double ds = 0.5 * (m_cum[i + 1] - m_cum[i - 1]);
    m_vertexCurvature[i] = ds > 1e-9 ? wrapAngle(segH[i] - segH[i - 1]) / ds : 0.0;
  }
  m_vertexCurvature[0] = n > 2 ? m_vertexCurvature[1] : 0.0;
  m_vertexCurvature[n - 1] = n > 2 ? m_vertexCurvature[n - 2] : 0.0;
}

size_t Polyline::segmentAt(double s) const {
  if (s <= 0) return 0;
  const auto it = std::upper_bound(m_cum.begin(), m_cum.end(), s);
  const size_t i = static_cast<size_t>(it - m_cum.begin());
  return std::min(i == 0 ? 0 : i - 1, m_pts.size() - 2);
}

Vec2 Polyline::point(double s) const {
  if (m_pts.size() == 1) return m_pts[0];
  const size_t i = segmentAt(s);
  const double len = m_cum[i + 1] - m_cum[i];
  const double t = len > 1e-12 ? (s - m_cum[i]) / len : 0.0;
  if (s < 0 || s > length()) {
    // Straight extrapolation past the ends.
    const Vec2 dir = (m_pts[i + 1] - m_pts[i]) / std::max(len, 1e-12);
    return s < 0 ? Vec2(m_pts[0] + s * dir) : Vec2(m_pts.back() + (s - length()) * dir);
  }
  return m_pts[i] + t * (m_pts[i + 1] - m_pts[i]);
}

double Polyline::heading(double s) const {
  const size_t i = segmentAt(s);
  const double len = m_cum[i + 1] - m_cum[i];
  const double t = std::clamp(len > 1e-12 ? (s - m_cum[i]) / len : 0.0, 0.0, 1.0);
  return wrapAngle(m_vertexHeading[i] + t * wrapAngle(m_vertexHeading[i + 1] - m_vertexHeading[i]));
}

double Polyline::curvature(double s) const {
  const size_t i = segmentAt(s);
  const double len = m_cum[i + 1] - m_cum[i];
  const double t = std::clamp(len > 1e-12 ? (s - m_cum[i]) / len : 0.0, 0.0, 1.0);
  return m_vertexCurvature[i] + t * (m_vertexCurvature[i + 1] - m_vertexCurvature[i]);
}

std::pair<double, double> Polyline::project(const Vec2& p, double s0, double s1) const {
  double bestD2 = std::numeric_limits<double>::infinity(), bestS = 0, bestLat = 0;
  size_t i0 = std::isfinite(s0) ? segmentAt(std::max(s0, 0.0)) : 0;
  size_t i1 = std::isfinite(s1) ? segmentAt(std::min(s1, length())) : m_pts.size() - 2;
  for (size_t i = i0; i <= i1; ++i) {
    const Vec2 a = m_pts[i], d = m_pts[i + 1] - a;
    const double l2 = d.squaredNorm();
    double t = l2 > 1e-12 ? (p - a).dot(d) / l2 : 0.0;
    // Past the ends, keep the straight extension so objects beyond the polyline project sensibly.
    if (i != 0 || !(t < 0)) t = std::max(t, 0.0);
    if (i + 2 != m_pts.size() || !(t > 1)) t = std::min(t, 1.0);
    const Vec2 q = a + t * d;
    const double d2 = (p - q).squaredNorm();
    if (d2 < bestD2) {
      bestD2 = d2;
      bestS = m_cum[i] + t * std::sqrt(l2);
      const Vec2 r = p - q;
      const double cross = d.x() * r.y() - d.y() * r.x();
      bestLat = (cross >= 0 ? 1.0 : -1.0) * std::sqrt(d2);
    }
  }
  return {bestS, bestLat};
}

std::vector<Vec2> Polyline::sampleOffset(double s0, double s1, double d, double step) const {
  std::vector<Vec2> out;
  const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / step)));
  for (int i = 0; i <= n; ++i) out.push_back(offsetPoint(s0 + (s1 - s0) * i / n, d));
  return out;
}

bool pointInPolygon(const Vec2& p, const std::vector<Vec2>& poly) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2 &a = poly[i], &b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

std::array<Vec2, 4> boxCorners(const Pose2& c, double length, double width) {
  const double hl = length / 2, hw = width / 2;
  return {c.apply({hl, hw}), c.apply({-hl, hw}), c.apply({-hl, -hw}), c.apply({hl, -hw})};
}

bool boxesOverlap(const Pose2& a, double la, double wa, const Pose2& b, double lb, double wb) {
  const auto ca = boxCorners(a, la, wa), cb = boxCorners(b, lb, wb);
  const double angles[4] = {a.heading, a.heading + kPi / 2, b.heading, b.heading + kPi / 2};
  for (double ang : angles) {
    const Vec2 axis(std::cos(ang), std::sin(ang));
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (const auto& p : ca) amin = std::min(amin, p.dot(axis)), amax = std::max(amax, p.dot(axis));
    for (const auto& p : cb) bmin = std::min(bmin, p.dot(axis)), bmax = std::max(bmax, p.dot(axis));
    if (amax < bmin || bmax < amin) return false;
  }
  return true;
}

}  // namespace td::engine::world
