// SE(2) poses on Eigen: x forward, y left, heading counter-clockwise from x (NAVSIM's convention).
#pragma once
#include <Eigen/Core>
#include <cmath>

namespace td::engine {

constexpr double kPi = 3.14159265358979323846;

// Wraps an angle to (-pi, pi].
inline double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

struct Pose2 {
  double x = 0.0, y = 0.0, heading = 0.0;

  Pose2() = default;
  Pose2(double x_, double y_, double h_) : x(x_), y(y_), heading(h_) {}

  // this ∘ other: `other` expressed in this frame, returned in the parent frame.
  Pose2 compose(const Pose2& o) const {
    const double c = std::cos(heading), s = std::sin(heading);
    return {x + c * o.x - s * o.y, y + s * o.x + c * o.y, wrapAngle(heading + o.heading)};
  }
  Pose2 inverse() const {
    const double c = std::cos(heading), s = std::sin(heading);
    return {-(c * x + s * y), s * x - c * y, wrapAngle(-heading)};
  }
  // `global` expressed in this pose's frame (NAVSIM convert_absolute_to_relative_se2_array).
  Pose2 relative(const Pose2& global) const { return inverse().compose(global); }
  // A point in this frame -> parent frame.
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const {
    const double c = std::cos(heading), s = std::sin(heading);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  // A parent-frame point -> this frame.
  Eigen::Vector2d applyInverse(const Eigen::Vector2d& p) const {
    const double c = std::cos(heading), s = std::sin(heading);
    const double dx = p.x() - x, dy = p.y() - y;
    return {c * dx + s * dy, -s * dx + c * dy};
  }
  Eigen::Vector2d position() const { return {x, y}; }
};

}  // namespace td::engine
