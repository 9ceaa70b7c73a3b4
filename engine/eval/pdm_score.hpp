// Entry point of the evaluator: per-scene metric cache (observation, map index, PDM-Closed
// reference) and scoring of one 8-pose trajectory into every NAVSIM v1.1 sub-score
// (navsim/evaluate/pdm_score.py).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "engine/eval/pdm_closed.hpp"
#include "engine/eval/pdm_scene.hpp"
#include "engine/eval/scorer.hpp"

namespace td::engine::eval {

// Version of what a MetricCache holds and means. Bump it whenever the cached content or its
// meaning changes, so that a cache kept by a caller (session, figures) is never scored by code that
// reads it differently. 2: observation with NAVSIM's first-seen track speed and box size,
// PDM-Closed scored with the 5 m progress threshold and cached as its unsimulated IDM poses
// (simulated once), route corrected with route_roadblock_correction.
constexpr int kMetricCacheVersion = 2;

// Everything that depends on the scene only, built once (metric_cache_processor.py).
struct MetricCache {
  int version = kMetricCacheVersion;
  std::string token;
  EgoInitialState ego;
  EgoState initialState;
  PdmObservation observation;  // 51 steps, GT boxes at 10 Hz
  Polyline centreline;
  DrivableIndex map;
  PdmClosedResult pdmClosed;        // the planner's best proposal
  std::vector<EgoState> pdmStates;  // its IDM poses simulated once, as in pdm_score (proposal 0)
  ProposalMetrics pdmMetrics;       // scored against the GT observation
  ScorerConfig config;
};

// Validates the scene (InputError naming the token) and builds the cache, running PDM-Closed.
MetricCache buildMetricCache(const PdmScene& scene, const ScorerConfig& config = {});

struct PdmResult {
  std::string token;
  double noAtFaultCollision = 0.0, drivableAreaCompliance = 0.0, drivingDirectionCompliance = 0.0;
  double timeToCollision = 0.0, egoProgress = 0.0, comfort = 0.0, score = 0.0;
  double rawProgress = 0.0;     // m, this trajectory (before NC*DAC)
  double pdmRawProgress = 0.0;  // m, PDM-Closed times its NC*DAC (the EP reference)
  std::array<bool, kNumComfortChecks> comfortChecks{};
  std::optional<CollisionEvent> atFaultCollision;
  std::optional<CollisionEvent> ttcInfraction;
  std::vector<EgoState> states;  // 41 simulated states
};

// Scores 8 ego-frame poses (x, y, heading at 0.5 ... 4.0 s). `source` names the input in errors.
// Throws Error when the cache was built with another kMetricCacheVersion.
PdmResult scoreTrajectory(const MetricCache& cache, const std::vector<Pose2>& poses,
                          const std::string& source = "trajectory");

}  // namespace td::engine::eval
