// PDM-Closed (Dauner et al. 2023, NAVSIM's EP reference) and the constant-velocity planner.
#pragma once
#include <vector>

#include "engine/core/se2.hpp"
#include "engine/eval/ego_state.hpp"
#include "engine/eval/pdm_scene.hpp"
#include "engine/eval/scorer.hpp"

namespace td::engine::eval {

// Reference §1 Observation/PDM-Closed: 5 IDM speed fractions x lateral offsets {0, -1, +1} m.
struct PdmClosedParams {
  std::vector<double> speedFractions = {0.2, 0.4, 0.6, 0.8, 1.0};
  std::vector<double> lateralOffsets = {0.0, -1.0, 1.0};
  double fallbackTargetVelocity = 15.0;  // m/s when the lane has no speed limit
  double minGapToLead = 1.0;             // m
  double headwayTime = 1.5;              // s
  double accelMax = 1.5;                 // m/s^2
  double decelMax = 3.0;                 // m/s^2
  double lookahead = 60.0;               // m of path checked for a leading object
};

struct PdmClosedResult {
  // The best proposal's 41 IDM poses (t = 0 ... 4 s), unsimulated: NAVSIM caches
  // PDMGenerator.generate_trajectory(argmax), the IDM unroll, and pdm_score simulates it once.
  std::vector<Pose2> reference;
  std::vector<EgoState> states;  // the best proposal as PDM-Closed simulated it for its own scoring
  int bestProposal = 0;
  double bestScore = 0.0;
  std::vector<double> proposalScores;
};

// IDM along the route centreline and its offsets, each proposal simulated with the LQR + bicycle
// and scored against the constant-velocity forecast of the current objects (PDM-Closed's own
// scorer with PDMScorerConfig's defaults, EP threshold 5 m in v1.1), best one kept (first argmax).
PdmClosedResult planPdmClosed(const PdmScene& scene, const DrivableIndex& map,
                              const Polyline& centreline, const PdmClosedParams& p = {});

// 8 ego-frame poses at 0.5 s taken from 41 global states (indices 5, 10, ..., 40).
std::vector<Pose2> posesFromStates(const EgoInitialState& ego, const std::vector<EgoState>& states);

// NAVSIM ConstantVelocityAgent: (|v| t, 0, 0) at t = 0.5 ... 4.0 s.
std::vector<Pose2> constantVelocityPoses(const EgoInitialState& ego);

}  // namespace td::engine::eval
