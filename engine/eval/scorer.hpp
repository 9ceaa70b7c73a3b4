// NAVSIM v1.1 PDM scorer (PDM/scoring/pdm_scorer.py): NC, DAC, DDC, TTC, raw EP and comfort of
// simulated proposals, EP normalisation and the PDMS aggregate.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "engine/eval/comfort.hpp"
#include "engine/eval/ego_state.hpp"
#include "engine/eval/pdm_scene.hpp"

namespace td::engine::eval {

// default_scoring_parameters.yaml (reference §1 Config defaults).
struct ScorerConfig {
  double progressWeight = 5.0, ttcWeight = 5.0, comfortWeight = 2.0, drivingDirectionWeight = 0.0;
  double stoppedSpeedThreshold = 5e-3;     // TTC
  double progressDistanceThreshold = 5.0;  // EP (PDMScorerConfig v1.1; it was 0.1 in v1.0)
  double drivingDirectionHorizon = 1.0, drivingDirectionCompliance = 2.0,
         drivingDirectionViolation = 6.0;
};

// nuPlan CollisionType, classified by get_collision_type (pdm_scorer_utils.py).
enum class CollisionType { StoppedEgo, StoppedTrack, ActiveFront, ActiveRear, ActiveLateral };
const char* collisionTypeName(CollisionType t);

struct CollisionEvent {
  std::string trackId;
  ObjectType objectType = ObjectType::Vehicle;
  CollisionType collisionType = CollisionType::ActiveFront;
  int step = 0;       // 0..40
  double time = 0.0;  // s
};

// Per-step ego areas (pdm_scorer._calculate_ego_area).
struct EgoAreas {
  bool multipleLanes = false, nonDrivable = false, oncoming = false, inIntersection = false;
};

struct ProposalMetrics {
  double noAtFaultCollision = 1.0;  // {0, 0.5, 1}
  double drivableAreaCompliance = 1.0;
  double drivingDirectionCompliance = 1.0;
  double timeToCollision = 1.0;
  double comfort = 1.0;
  std::array<bool, kNumComfortChecks> comfortChecks{};
  double rawProgress = 0.0;  // m along the centreline, clipped at 0 (before the NC*DAC factor)
  std::optional<CollisionEvent> atFaultCollision;  // the earliest at-fault collision
  std::optional<CollisionEvent> ttcInfraction;
  std::vector<EgoAreas> areas;
  double multiplier() const { return noAtFaultCollision * drivableAreaCompliance; }
};

struct ScoringContext {
  const PdmObservation* observation = nullptr;  // >= 51 steps for TTC look-ahead
  const Polyline* centreline = nullptr;
  const DrivableIndex* map = nullptr;
  ScorerConfig config;
};

// nuPlan's get_agent_relative_angle from the ego rear axle to an object centre, in [0, pi], or NaN
// when the distance is 0 or the rounded dot product leaves [-1, 1] (no clipping, as nuPlan).
double agentRelativeAngle(const EgoState& ego, const Vec2& agent);

// Every metric of one simulated proposal (41 states), except the normalised EP.
ProposalMetrics scoreProposal(const std::vector<EgoState>& states, const ScoringContext& ctx);

// Reference §1 EP: raw * NC * DAC, normalised by the maximum over the proposals if that exceeds the
// threshold; otherwise 1 (0 where NC * DAC = 0).
std::vector<double> normalisedProgress(const std::vector<ProposalMetrics>& proposals,
                                       double threshold);

// PDMS = NC * DAC * (5 TTC + 5 EP + 2 C + 0 DDC) / 12.
double aggregateScore(const ProposalMetrics& m, double ep, const ScorerConfig& c);

}  // namespace td::engine::eval
