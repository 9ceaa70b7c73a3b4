// The PDM metrics, following navsim v1.1 pdm_scorer.py step by step (reference §1).
#include "engine/eval/scorer.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"

namespace td::engine::eval {

const char* collisionTypeName(CollisionType t) {
  switch (t) {
    case CollisionType::StoppedEgo:
      return "stopped_ego";
    case CollisionType::StoppedTrack:
      return "stopped_track";
    case CollisionType::ActiveFront:
      return "active_front";
    case CollisionType::ActiveRear:
      return "active_rear";
    case CollisionType::ActiveLateral:
      return "active_lateral";
  }
  return "?";
}

// nuPlan idm/utils.get_agent_relative_angle: arccos of the ego heading vector dotted with the unit
// rear-axle -> agent vector, without clipping. A zero distance (0/0) or a rounded dot product just
// above 1 gives NaN, which is neither ahead (< 30 deg) nor behind (> 150 deg): every comparison
// with NaN is false, as in is_agent_ahead / is_agent_behind.
double agentRelativeAngle(const EgoState& ego, const Vec2& agent) {
  const Vec2 d = agent - Vec2(ego.x, ego.y);
  const double n = std::sqrt(d.x() * d.x() + d.y() * d.y());  // np.linalg.norm
  const double dot = std::cos(ego.heading) * (d.x() / n) + std::sin(ego.heading) * (d.y() / n);
  return std::acos(dot);  // NaN outside [-1, 1] or for n = 0
}

namespace {

// is_agent_ahead / is_agent_behind tolerances, np.deg2rad(30) and np.deg2rad(150) (x * (pi / 180)).
constexpr double kAheadAngle = 30.0 * (kPi / 180.0);
constexpr double kBehindAngle = 150.0 * (kPi / 180.0);
constexpr double kCollisionStoppedSpeed = 5e-2;  // get_collision_type default

CollisionType classifyCollision(const EgoState& ego, const Polygon& egoPoly,
                                const ObservedObject& obj, const ObservedTrack& track) {
  if (std::hypot(ego.vx, ego.vy) <= kCollisionStoppedSpeed) return CollisionType::StoppedEgo;
  if (!isAgentType(track.type) || track.speed <= kCollisionStoppedSpeed)
    return CollisionType::StoppedTrack;
  if (agentRelativeAngle(ego, obj.centre) > kBehindAngle) return CollisionType::ActiveRear;
  // Front bumper: exterior coords[0] (FL) to coords[3] (FR).
  if (segmentIntersectsPolygon(egoPoly[0], egoPoly[3], obj.corners))
    return CollisionType::ActiveFront;
  return CollisionType::ActiveLateral;
}

bool contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

}  // namespace

ProposalMetrics scoreProposal(const std::vector<EgoState>& states, const ScoringContext& ctx) {
  if (states.size() != static_cast<size_t>(kNumStates))
    throw Error("scoreProposal: expected " + std::to_string(kNumStates) + " states");
  const PdmObservation& obs = *ctx.observation;
  if (obs.steps.size() < static_cast<size_t>(kNumStates + 9))
    throw Error("scoreProposal: observation needs at least 50 steps for the TTC look-ahead");
  const DrivableIndex& map = *ctx.map;
  const ScorerConfig& cfg = ctx.config;
  ProposalMetrics m;
  const int n = kNumStates;

  std::vector<Polygon> poly(n);
  std::vector<Aabb> box(n);
  std::vector<Vec2> centre(n);
  m.areas.resize(n);
  for (int t = 0; t < n; ++t) {
    poly[t] = egoFootprint(states[t]);
    box[t] = Aabb::of(poly[t]);
    centre[t] = egoCentre(states[t]);
    // Ego areas from the 4 corners plus the centre.
    EgoAreas& a = m.areas[t];
    int lanesTouched = 0;
    bool oneLaneHasAll = false;
    bool onRoute = false;
    for (size_t l = 0; l < map.numLanes(); ++l) {
      int inside = 0;
      for (const Vec2& c : poly[t]) inside += map.inLane(l, c) ? 1 : 0;
      if (inside > 0) ++lanesTouched;
      if (inside == 4) oneLaneHasAll = true;
      if (map.laneOnRoute(l) && map.inLane(l, centre[t])) onRoute = true;
    }
    a.multipleLanes = lanesTouched > 1 && !oneLaneHasAll;
    int cornersOnRoad = 0;
    for (const Vec2& c : poly[t]) cornersOnRoad += map.drivable(c) ? 1 : 0;
    a.nonDrivable = cornersOnRoad < 4;
    a.oncoming = !onRoute;
    a.inIntersection = map.inIntersection(Vec2(states[t].x, states[t].y));
  }

  // NC: at-fault collisions, 0 for agents and 0.5 for static objects; non-at-fault ones are ignored
  // from then on (_calculate_no_at_fault_collision).
  {
    std::vector<int> ignored;
    for (int t = 0; t < n; ++t) {
      for (const ObservedObject& o : obs.steps[t]) {
        if (!o.box.overlaps(box[t]) || contains(ignored, o.track)) continue;
        if (!polygonsIntersect(poly[t], o.corners)) continue;
        const ObservedTrack& track = obs.tracks[o.track];
        const CollisionType type = classifyCollision(states[t], poly[t], o, track);
        const bool laneOrOffroad = m.areas[t].multipleLanes || m.areas[t].nonDrivable;
        const bool atFault = type == CollisionType::ActiveFront ||
                             type == CollisionType::StoppedTrack ||
                             (type == CollisionType::ActiveLateral && laneOrOffroad);
        if (atFault) {
          // NC is the minimum over the at-fault collisions; the reported event is the earliest
          // one (pdm_scorer._collision_time_idcs = min(time_idx, ...)), the first found at it.
          const double score = isAgentType(track.type) ? 0.0 : 0.5;
          m.noAtFaultCollision = std::min(m.noAtFaultCollision, score);
          if (!m.atFaultCollision)
            m.atFaultCollision = CollisionEvent{track.id, track.type, type, t, t * kSimDt};
        } else {
          ignored.push_back(o.track);
        }
      }
    }
  }

  // DAC: any step with a corner off every drivable polygon.
  for (int t = 0; t < n; ++t) {
    if (m.areas[t].nonDrivable) m.drivableAreaCompliance = 0.0;
  }

  // DDC (weight 0 in v1.1): centre displacement while oncoming, summed over the windows
  // [t - 1 s, t] of every time step, worst window scored
  // (pdm_scorer._calculate_driving_direction_compliance).
  {
    const int horizon = static_cast<int>(std::lround(cfg.drivingDirectionHorizon / kSimDt));
    std::vector<double> prog(n, 0.0);
    for (int t = 1; t < n; ++t)
      prog[t] = m.areas[t].oncoming ? (centre[t] - centre[t - 1]).norm() : 0.0;
    double worst = 0.0;
    for (int t = 0; t < n; ++t) {
      double s = 0.0;
      for (int k = std::max(0, t - horizon); k <= t; ++k) s += prog[k];
      worst = std::max(worst, s);
    }
    m.drivingDirectionCompliance = worst < cfg.drivingDirectionCompliance  ? 1.0
                                   : worst < cfg.drivingDirectionViolation ? 0.5
                                                                           : 0.0;
  }

  // EP raw: centre end point minus start point projected on the centreline, clipped at 0.
  m.rawProgress =
      std::max(0.0, ctx.centreline->project(centre[n - 1]) - ctx.centreline->project(centre[0]));

  // TTC: the footprint moved along the heading for 0, 0.3, 0.6, 0.9 s, against the objects then.
  {
    std::vector<int> ignored;
    bool done = false;
    for (int t = 0; t < n && !done; ++t) {
      const double speed = std::hypot(states[t].vx, states[t].vy);
      if (speed < cfg.stoppedSpeedThreshold) continue;
      const Vec2 dir(std::cos(states[t].heading) * speed, std::sin(states[t].heading) * speed);
      for (int k = 0; k < 10 && !done; k += 3) {
        const Vec2 shift = dir * (k * kSimDt);
        Polygon moved = poly[t];
        for (Vec2& c : moved) c += shift;
        Aabb mb = box[t];
        mb.minX += shift.x();
        mb.maxX += shift.x();
        mb.minY += shift.y();
        mb.maxY += shift.y();
        for (const ObservedObject& o : obs.steps[t + k]) {
          if (!o.box.overlaps(mb) || contains(ignored, o.track)) continue;
          if (!polygonsIntersect(moved, o.corners)) continue;
          const double angle = agentRelativeAngle(states[t], o.centre);
          const bool laneOffroadOrJunction =
              m.areas[t].multipleLanes || m.areas[t].nonDrivable || m.areas[t].inIntersection;
          if (angle < kAheadAngle || (laneOffroadOrJunction && !(angle > kBehindAngle))) {
            m.timeToCollision = 0.0;
            const ObservedTrack& track = obs.tracks[o.track];
            m.ttcInfraction =
                CollisionEvent{track.id, track.type, CollisionType::ActiveFront, t, t * kSimDt};
            done = true;  // the score is already 0; later steps cannot change it
            break;
          }
          ignored.push_back(o.track);
        }
      }
    }
  }

  m.comfortChecks = comfortChecks(states);
  m.comfort = std::all_of(m.comfortChecks.begin(), m.comfortChecks.end(), [](bool b) { return b; })
                  ? 1.0
                  : 0.0;
  return m;
}

std::vector<double> normalisedProgress(const std::vector<ProposalMetrics>& proposals,
                                       double threshold) {
  std::vector<double> raw(proposals.size());
  double best = 0.0;
  for (size_t i = 0; i < proposals.size(); ++i) {
    raw[i] = proposals[i].rawProgress * proposals[i].multiplier();
    best = std::max(best, raw[i]);
  }
  std::vector<double> ep(proposals.size());
  for (size_t i = 0; i < proposals.size(); ++i) {
    if (best > threshold)
      ep[i] = raw[i] / best;
    else
      ep[i] = proposals[i].multiplier() == 0.0 ? 0.0 : 1.0;
  }
  return ep;
}

double aggregateScore(const ProposalMetrics& m, double ep, const ScorerConfig& c) {
  const double weighted =
      (c.progressWeight * ep + c.ttcWeight * m.timeToCollision + c.comfortWeight * m.comfort +
       c.drivingDirectionWeight * m.drivingDirectionCompliance) /
      (c.progressWeight + c.ttcWeight + c.comfortWeight + c.drivingDirectionWeight);
  return m.multiplier() * weighted;
}

}  // namespace td::engine::eval
