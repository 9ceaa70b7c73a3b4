// Planar geometry for the world: arc-length polylines with smooth headings, polygons, oriented boxes.
#pragma once
#include <Eigen/Core>
#include <array>
#include <limits>
#include <utility>
#include <vector>

#include "engine/core/se2.hpp"

namespace td::engine::world {

using Vec2 = Eigen::Vector2d;

// A polyline parametrised by arc length s. Heading is interpolated between vertex headings so that
// lateral offsets (lanes) move smoothly along curves.
class Polyline {
 public:
  Polyline() = default;
  explicit Polyline(std::vector<Vec2> points);
  double length() const { return m_cum.empty() ? 0.0 : m_cum.back(); }
  bool empty() const { return m_pts.size() < 2; }
  Vec2 point(double s) const;
  double heading(double s) const;
  double curvature(double s) const;
  Vec2 leftNormal(double s) const {
    const double h = heading(s);
    return {-std::sin(h), std::cos(h)};
  }
  // The point at arc length s shifted by d to the left.
  Vec2 offsetPoint(double s, double d) const { return point(s) + d * leftNormal(s); }
  // Nearest point on [s0, s1]: returns (s, signed lateral distance, left positive).
  std::pair<double, double> project(const Vec2& p, double s0 = -std::numeric_limits<double>::infinity(),
                                    double s1 = std::numeric_limits<double>::infinity()) const;
  const std::vector<Vec2>& points() const { return m_pts; }
  // Samples [s0, s1] every `step` metres at lateral offset d (both ends included).
  std::vector<Vec2> sampleOffset(double s0, double s1, double d, double step = 1.0) const;

 private:
  size_t segmentAt(double s) const;
  std::vector<Vec2> m_pts;
  std::vector<double> m_cum, m_vertexHeading, m_vertexCurvature;
};

// Ray-casting point-in-polygon (boundary counts as inside up to floating point).
bool pointInPolygon(const Vec2& p, const std::vector<Vec2>& poly);

// The 4 corners of a box centred at `center` (FL, RL, RR, FR like nuPlan).
std::array<Vec2, 4> boxCorners(const Pose2& center, double length, double width);
// Separating-axis test for two oriented boxes.
bool boxesOverlap(const Pose2& a, double la, double wa, const Pose2& b, double lb, double wb);

// The ego vehicle (NAVSIM / nuPlan Chrysler Pacifica): pose is the rear axle.
struct EgoVehicle {
  static constexpr double kWidth = 2.297, kFrontLength = 4.049, kRearLength = 1.127, kWheelBase = 3.089;
  static constexpr double kLength = kFrontLength + kRearLength;
  static constexpr double kRearAxleToCenter = kLength / 2 - kRearLength;  // 1.461
  static Pose2 center(const Pose2& rearAxle) { return rearAxle.compose(Pose2(kRearAxleToCenter, 0, 0)); }
};

}  // namespace td::engine::world
