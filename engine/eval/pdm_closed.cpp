// PDM-Closed: IDM speed profiles x lateral offsets, simulated and scored; constant-velocity
// planner.
#include "engine/eval/pdm_closed.hpp"

#include <algorithm>
#include <cmath>

#include "engine/eval/simulator.hpp"
#include "engine/eval/traffic_lights.hpp"
#include "engine/eval/trajectory.hpp"

namespace td::engine::eval {

namespace {

struct Lead {
  bool found = false;
  double gap = 0.0;  // m from the ego front bumper to the object's nearest point along the path
  double velocity = 0.0;  // object velocity along the path
};

// Nearest object whose box meets the corridor (ego width) ahead of the ego along the path.
Lead findLead(const Polyline& path, double rearProgress, const std::vector<ObservedObject>& objects,
              double lookahead) {
  Lead lead;
  const double front = rearProgress + kEgoRearAxleToCentre + kEgoHalfLength;
  const double halfWidth = 0.5 * kEgoWidth;
  for (const ObservedObject& o : objects) {
    // Project the corners; the object is in the corridor if it overlaps it laterally and ahead.
    double sMin = 1e300, sMax = -1e300, latMin = 1e300, latMax = -1e300;
    for (const Vec2& c : o.corners) {
      const double s = path.project(c);
      const Pose2 on = path.interpolate(s);
      const Vec2 d = c - on.position();
      const double lat = -std::sin(on.heading) * d.x() + std::cos(on.heading) * d.y();
      sMin = std::min(sMin, s);
      sMax = std::max(sMax, s);
      latMin = std::min(latMin, lat);
      latMax = std::max(latMax, lat);
    }
    if (latMin > halfWidth || latMax < -halfWidth) continue;
    if (sMax < front || sMin > front + lookahead) continue;
    if (sMax >= path.length() - 1e-6 && sMin >= path.length() - 1e-6)
      continue;  // beyond the path end
    const double gap = std::max(0.0, sMin - front);
    if (!lead.found || gap < lead.gap) {
      const Pose2 on = path.interpolate(path.project(o.centre));
      lead.found = true;
      lead.gap = gap;
      lead.velocity = std::cos(on.heading) * o.velocity.x() + std::sin(on.heading) * o.velocity.y();
    }
  }
  return lead;
}

}  // namespace

PdmClosedResult planPdmClosed(const PdmScene& scene, const DrivableIndex& map,
                              const Polyline& centreline, const PdmClosedParams& p) {
  const EgoState initial = initialEgoState(scene.ego);
  const Vec2 rear(initial.x, initial.y);
  // Speed limit of the starting lane (nearest on-route lane), else the fallback.
  double speedLimit = p.fallbackTargetVelocity;
  if (const auto lane = map.startingLane(rear)) {
    if (map.lane(*lane).speedLimit > 0.0) speedLimit = map.lane(*lane).speedLimit;
  }
  // The planner sees the current objects forecast with constant velocity.
  const PdmObservation forecast = constantVelocityObservation(scene.tracks, kNumStates + 9);
  // Red on-route connectors are static obstacles for the IDM only (NAVSIM v1.1).
  const std::vector<Polygon> redLights = redLightPolygons(scene);
  // The path starts at the ego's projection on the centreline.
  const double s0 = centreline.project(rear);
  const Polyline base = centreline.sub(s0, centreline.length());

  ScoringContext ctx;
  ctx.observation = &forecast;
  ctx.centreline = &centreline;
  ctx.map = &map;
  // PDMClosedPlanner's PDMScorer uses PDMScorerConfig() as is: progress threshold 5 m in v1.1.
  ctx.config = ScorerConfig{};

  std::vector<std::vector<Pose2>> references;
  std::vector<std::vector<EgoState>> simulated;
  std::vector<ProposalMetrics> metrics;
  for (double offset : p.lateralOffsets) {
    const Polyline path = base.offset(offset);
    for (double fraction : p.speedFractions) {
      const double target = std::max(0.1, fraction * speedLimit);
      std::vector<Pose2> ref(kNumStates);
      double prog = path.project(rear);
      double v = std::max(0.0, initial.vx);
      ref[0] = path.interpolate(prog);
      for (int t = 1; t < kNumStates; ++t) {
        // IDM (Treiber et al.): a = a_max (1 - (v/v0)^4 - (s*/s)^2), s* = s0 + vT + v dv / (2
        // sqrt(ab)).
        double accel = p.accelMax * (1.0 - std::pow(v / target, 4.0));
        Lead lead = findLead(path, prog, forecast.steps[t - 1], p.lookahead);
        if (const auto red = redLightGap(path, prog, redLights, p.lookahead))
          if (!lead.found || *red < lead.gap) lead = {true, *red, 0.0};
        if (lead.found) {
          const double sStar = p.minGapToLead + v * p.headwayTime +
                               v * (v - lead.velocity) / (2.0 * std::sqrt(p.accelMax * p.decelMax));
          const double gap = std::max(lead.gap, p.minGapToLead);
          accel -= p.accelMax * std::pow(std::max(0.0, sStar) / gap, 2.0);
        }
        accel = std::clamp(accel, -p.decelMax, p.accelMax);
        prog += v * kSimDt;
        v = std::max(0.0, v + accel * kSimDt);
        ref[t] = path.interpolate(prog);
      }
      simulated.push_back(simulate(ref, initial));
      references.push_back(std::move(ref));
      metrics.push_back(scoreProposal(simulated.back(), ctx));
    }
  }
  const std::vector<double> ep = normalisedProgress(metrics, ctx.config.progressDistanceThreshold);
  PdmClosedResult r;
  r.bestScore = -1.0;
  for (size_t i = 0; i < metrics.size(); ++i) {
    const double s = aggregateScore(metrics[i], ep[i], ctx.config);
    r.proposalScores.push_back(s);
    if (s > r.bestScore) {  // first maximum, like argmax
      r.bestScore = s;
      r.bestProposal = static_cast<int>(i);
    }
  }
  r.states = simulated[r.bestProposal];
  r.reference = references[r.bestProposal];
  return r;
}

std::vector<Pose2> posesFromStates(const EgoInitialState& ego,
                                   const std::vector<EgoState>& states) {
  std::vector<Pose2> poses;
  for (int k = 1; k <= kNumTrajectoryPoses; ++k)
    poses.push_back(ego.rearAxle.relative(states[5 * k].pose()));
  return poses;
}

std::vector<Pose2> constantVelocityPoses(const EgoInitialState& ego) {
  const double speed = std::hypot(ego.vx, ego.vy);
  std::vector<Pose2> poses;
  for (int k = 1; k <= kNumTrajectoryPoses; ++k)
    poses.emplace_back(speed * k * kTrajectoryInterval, 0.0, 0.0);
  return poses;
}

}  // namespace td::engine::eval
