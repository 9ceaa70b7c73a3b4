// Metric cache construction and trajectory scoring (agent proposal scored next to PDM-Closed).
#include "engine/eval/pdm_score.hpp"

#include "engine/core/error.hpp"
#include "engine/eval/simulator.hpp"
#include "engine/eval/trajectory.hpp"

namespace td::engine::eval {

MetricCache buildMetricCache(const PdmScene& scene, const ScorerConfig& config) {
  validateScene(scene);
  MetricCache c;
  c.token = scene.token;
  c.ego = scene.ego;
  c.config = config;
  c.initialState = initialEgoState(scene.ego);
  c.observation = interpolateObservation(scene.tracks);
  c.centreline = Polyline(scene.map.routeCentreline);
  c.map = DrivableIndex(scene.map);
  c.pdmClosed = planPdmClosed(scene, c.map, c.centreline);
  // The metric cache holds PDM-Closed's unsimulated IDM trajectory; pdm_score.py samples it at
  // 0, 0.1, ..., 4 s and simulates it once, as proposal 0 next to the agent's.
  c.pdmStates = simulate(c.pdmClosed.reference, c.initialState);
  ScoringContext ctx{&c.observation, &c.centreline, &c.map, c.config};
  c.pdmMetrics = scoreProposal(c.pdmStates, ctx);
  return c;
}

PdmResult scoreTrajectory(const MetricCache& cache, const std::vector<Pose2>& poses,
                          const std::string& source) {
  if (cache.version != kMetricCacheVersion)
    throw Error("metric cache of scene " + cache.token + " has version " +
                std::to_string(cache.version) + ", this build scores version " +
                std::to_string(kMetricCacheVersion) + ": rebuild it");
  const std::vector<Pose2> ref = referencePoses(cache.ego, poses, source);
  PdmResult r;
  r.token = cache.token;
  r.states = simulate(ref, cache.initialState);
  ScoringContext ctx{&cache.observation, &cache.centreline, &cache.map, cache.config};
  const ProposalMetrics m = scoreProposal(r.states, ctx);
  // Proposals = [PDM-Closed, agent]; only EP couples them (reference §1 Pipeline step 5).
  const std::vector<double> ep =
      normalisedProgress({cache.pdmMetrics, m}, cache.config.progressDistanceThreshold);
  r.noAtFaultCollision = m.noAtFaultCollision;
  r.drivableAreaCompliance = m.drivableAreaCompliance;
  r.drivingDirectionCompliance = m.drivingDirectionCompliance;
  r.timeToCollision = m.timeToCollision;
  r.comfort = m.comfort;
  r.comfortChecks = m.comfortChecks;
  r.egoProgress = ep[1];
  r.score = aggregateScore(m, ep[1], cache.config);
  r.rawProgress = m.rawProgress;
  r.pdmRawProgress = cache.pdmMetrics.rawProgress * cache.pdmMetrics.multiplier();
  r.atFaultCollision = m.atFaultCollision;
  r.ttcInfraction = m.ttcInfraction;
  return r;
}

}  // namespace td::engine::eval
