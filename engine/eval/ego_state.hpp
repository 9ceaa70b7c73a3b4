// Ego state array of the PDM simulator (PDM/utils/pdm_enums.py StateIndex) and Pacifica geometry.
#pragma once
#include <array>
#include <cmath>
#include <vector>

#include "engine/eval/geometry.hpp"

namespace td::engine::eval {

// Reference §1 "Ego state array": rear-axle pose, ego-frame dynamics, steering.
struct EgoState {
  double x = 0.0, y = 0.0, heading = 0.0;
  double vx = 0.0, vy = 0.0, ax = 0.0, ay = 0.0;
  double steeringAngle = 0.0, steeringRate = 0.0, angularVelocity = 0.0, angularAcceleration = 0.0;
  Pose2 pose() const { return {x, y, heading}; }
};

// nuPlan get_pacifica_parameters() (reference §1 Vehicle).
constexpr double kEgoWidth = 2.297;
constexpr double kEgoFrontLength = 4.049;
constexpr double kEgoRearLength = 1.127;
constexpr double kEgoWheelBase = 3.089;
constexpr double kEgoHalfLength = (kEgoFrontLength + kEgoRearLength) / 2.0;  // 2.588
constexpr double kEgoRearAxleToCentre = kEgoHalfLength - kEgoRearLength;     // 1.461

constexpr int kNumSimSteps = 40;  // proposal_sampling: 40 poses at 0.1 s
constexpr int kNumStates = kNumSimSteps + 1;
constexpr double kSimDt = 0.1;

// Box centre of the ego from the rear axle.
inline Vec2 egoCentre(const EgoState& s) {
  return {s.x + kEgoRearAxleToCentre * std::cos(s.heading),
          s.y + kEgoRearAxleToCentre * std::sin(s.heading)};
}
// Footprint corners FL, RL, RR, FR (state_array_to_coords_array).
inline Polygon egoFootprint(const EgoState& s) {
  const Vec2 c = egoCentre(s);
  return boxCorners(c.x(), c.y(), s.heading, 2.0 * kEgoHalfLength, kEgoWidth);
}

}  // namespace td::engine::eval
