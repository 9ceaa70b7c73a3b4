// The expert ego of a simulated log: what it follows, when it changes lane or overtakes round a
// blockage, when it waits at or commits to a junction, and how fast it drives (IDM on the nearest
// leader or stop line, a curvature speed limit, jerk limits).
#include <algorithm>
#include <cmath>
#include <optional>

#include "engine/world/sim_state.hpp"

namespace td::engine::world::sim {
namespace {

constexpr IdmParams kEgoIdm{1.5, 2.0, 1.5, 3.0, -4.0};
// Behind a standing obstacle the expert stops farther back, leaving room to steer round it.
constexpr IdmParams kEgoIdmStatic{1.5, 2.0, 1.5, 9.0, -4.0};

// What the ego sees ahead on its own path within `horizon`.
Leader egoLeader(const SimState& s, const std::vector<Obstacle>& obstacles, double horizon) {
  const Ego& ego = s.ego;
  return findLeader(
      s.route, 1, ego.u, [&](double uu) { return ego.offset(uu); }, EgoVehicle::kFrontLength,
      EgoVehicle::kWidth / 2, horizon, obstacles, &ego);
}

// Trial lane change: the ego's corridor box by box along the manoeuvre against every object, now
// and predicted.
bool pathFree(const SimState& s, const std::vector<Obstacle>& obstacles, const Ego& trial,
              double len) {
  const Ego& ego = s.ego;
  const Polyline& route = s.route;
  for (double du = 0; du <= len + 30; du += 1.0) {
    const double uu = ego.u + du, d = trial.offset(uu);
    const Vec2 p = route.offsetPoint(uu, d);
    const Pose2 c = EgoVehicle::center(Pose2(p.x(), p.y(), route.heading(uu)));
    const double tArrive = du / std::max(ego.v, 2.0);
    for (const auto& o : obstacles) {
      if (o.self == &ego) continue;
      const Vec2 op = o.pose.position() + std::min(tArrive, 4.0) * o.vel;
      if ((op - c.position()).norm() > 12) continue;
      const Pose2 opose(op.x(), op.y(), o.pose.heading);
      if (boxesOverlap(c, EgoVehicle::kLength + 3.0, EgoVehicle::kWidth + 0.6, opose, o.length,
                       o.width))
        return false;
    }
  }
  return true;
}

double changeLength(const Ego& ego) {
  return std::clamp(2.8 * ego.v, 12.0, 32.0);
}

// Back from the oncoming lane once the blockage is behind.
void returnFromOvertake(SimState& s, const std::vector<Obstacle>& obstacles, double horizon,
                        Leader& lead) {
  Ego& ego = s.ego;
  if (ego.u - EgoVehicle::kRearLength > ego.passU + 4.0) {
    const double len = changeLength(ego);
    Ego trial = ego;
    trial.d0 = ego.d1, trial.d1 = s.net.laneOffset(ego.lane, 1), trial.lcU0 = ego.u,
    trial.lcU1 = ego.u + len;
    if (pathFree(s, obstacles, trial, len)) {
      ego = trial;
      ego.overtaking = false;
      ++s.laneChanges;
      lead = egoLeader(s, obstacles, horizon);
    }
  }
}

// Overtaking through the oncoming lane on a one-lane road: where the blockage ahead (the static
// lead and the standing objects chained to it) ends, or nothing when oncoming traffic, a long
// blockage or a junction rules the overtake out.
std::optional<double> overtakeEnd(const SimState& s, const std::vector<Obstacle>& obstacles,
                                  const Leader& lead, double len) {
  const Ego& ego = s.ego;
  const Polyline& route = s.route;
  const double w = s.net.laneWidth;
  // The blockage: static objects in the ego's lane from the lead on (a car and its cones).
  const auto prLead = route.project(lead.obs->pose.position());
  double passU = prLead.first;
  for (int pass = 0; pass < 6; ++pass) {  // grow over chains of standing objects
    const double before = passU;
    for (const auto& o : obstacles) {
      if (!o.isStatic) continue;
      const auto pr = route.project(o.pose.position(), ego.u, ego.u + lead.gap + 80);
      if (std::abs(pr.second - ego.d1) < w && pr.first >= prLead.first - 1 && pr.first < passU + 12)
        passU = std::max(passU, pr.first + 0.5 * o.length);
    }
    if (passU == before) break;
  }
  // Oncoming cars must stay away until the ego is back in its lane (a short blockage only: no
  // overtaking a queue).
  const double dist = passU + 4.0 + len + EgoVehicle::kLength - ego.u;
  const double tm = ego.v > 3.0 ? dist / ego.v : std::sqrt(2.0 * dist / 1.2);
  bool free = true;
  if (passU - prLead.first > 25.0) free = false;
  for (const auto& v : s.vehicles) {
    if (!v.alive || v.ref != &route || v.dir > 0 || v.u < ego.u - 5) continue;
    if (v.u - v.v * (tm + 2.0) < ego.u + dist + 8.0) free = false;
  }
  if (nearAnyJunction(s.net, passU, 60, 5) || nearAnyJunction(s.net, ego.u, 45, 5)) free = false;
  if (!free) return std::nullopt;
  return passU;
}

// Lane change around a static blockage when the neighbouring lane is free; on a one-lane road an
// overtake through the oncoming lane when no oncoming car is near for the whole manoeuvre.
void avoidBlockage(SimState& s, const std::vector<Obstacle>& obstacles, double horizon,
                   Leader& lead) {
  Ego& ego = s.ego;
  const RoadNetwork& net = s.net;
  const double w = net.laneWidth;
  const double len = changeLength(ego);
  for (int side : {1, -1}) {
    const int k = ego.lane + side;
    const bool overtake = net.lanes == 1 && side == 1 && ego.lane == 0;
    if (!overtake && (k < 0 || k >= net.lanes)) continue;
    if (lead.gap < 0.45 * len) continue;
    Ego trial = ego;
    trial.d0 = ego.d1, trial.d1 = overtake ? net.laneOffset(0, -1) : net.laneOffset(k, 1),
    trial.lcU0 = ego.u, trial.lcU1 = ego.u + len;
    bool free = pathFree(s, obstacles, trial, len);
    // Nobody close behind in the target lane.
    for (const auto& o : obstacles) {
      if (!free || o.self == &ego || o.isStatic) continue;
      const auto pr = s.route.project(o.pose.position(), ego.u - 30, ego.u);
      if (std::abs(pr.second - trial.d1) < w / 2 && pr.first > ego.u - 30 && pr.first <= ego.u)
        free = false;
    }
    double passU = 0;
    if (free && overtake) {
      const auto end = overtakeEnd(s, obstacles, lead, len);
      free = end.has_value();
      if (end) passU = *end;
    }
    if (free) {
      ego = trial;
      if (overtake) {
        ego.overtaking = true;
        ego.passU = passU;
      } else {
        ego.lane = k;
      }
      ++s.laneChanges;
      lead = egoLeader(s, obstacles, horizon);
      break;
    }
  }
}

// Junctions: stop at red (and at yellow when it can stop comfortably), wait while conflicting
// traffic holds the junction or will reach it before the ego has crossed; else commit. A stop
// line it waits at becomes the leader when it is nearer.
void approachJunctions(SimState& s, double t, Leader& lead) {
  const Ego& ego = s.ego;
  const void* self = &ego;
  const RoadNetwork& net = s.net;
  const double egoFront = ego.u + EgoVehicle::kFrontLength;
  for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
    const auto& j = net.junctions[ji];
    if (ego.cleared(j)) {
      releaseJunction(s, ji, self);
      continue;
    }
    const double g = (j.uEntry - 1.0) - egoFront;  // to the stop line
    if (g > std::max(60.0, ego.v * ego.v / 2.0 + 20.0)) continue;
    const bool held = holdsJunction(s, ji, self);
    const auto light = j.signal(true, t);
    const bool canStop = g > ego.v * ego.v / (2 * 3.0) + 0.5;
    bool wait = false;
    if (held) {
      // Committed; it gives the junction back only if the light changed while it can still stop.
      if (j.signalized && light != data::TrafficLightStatus::kGreen && canStop) {
        releaseJunction(s, ji, self);
        wait = true;
      }
    } else if (g > -0.5) {
      if (j.signalized && light == data::TrafficLightStatus::kRed) wait = true;
      if (j.signalized && light == data::TrafficLightStatus::kYellow && canStop) wait = true;
      if (conflictingHold(s, ji, self, true, 1)) wait = true;
      if (!wait) {
        // Time to clear the junction box from here.
        const double dist = std::max(g, 0.0) + (j.uExit - j.uEntry) + EgoVehicle::kLength + 2.0;
        const double tClear =
            ego.v > 3.0 ? dist / ego.v : (-ego.v + std::sqrt(ego.v * ego.v + 2.4 * dist)) / 1.2;
        for (const auto& v : s.vehicles) {
          if (!v.alive || v.parked || v.holding) continue;
          for (const auto& pass : v.passes) {
            if (pass.junction != static_cast<int>(ji) || pass.done) continue;
            if (!conflicts(net, ji, true, 1, pass.routeAxis, v.dir)) continue;
            const double gv = (pass.stopU - v.u) * v.dir - v.length / 2;
            if (gv < -0.5) continue;  // inside: it holds the junction
            if (v.v < 1.0 && gv > 3.0) continue;
            if (gv / std::max(v.v, 1.0) < tClear + 1.5) wait = true;
          }
        }
      }
      if (!wait && g < ego.v * ego.v / (2 * 2.0) + 5.0) s.holds[ji].push_back({self, true, 1});
    }
    if (wait) {
      const double gap = std::max(g, 0.05);
      if (gap < lead.gap) lead = {gap, 0.0, nullptr};
    }
  }
}

// Curvature-limited desired speed over the lookahead (|a_lat| <= 2 m/s^2, braking 1.5 m/s^2).
double curveSpeed(const SimState& s) {
  const Ego& ego = s.ego;
  double v0 = s.net.speedLimit;
  for (double ds = 0; ds < 80; ds += 2.0) {
    // Curvature of the ego's own offset path, kappa / (1 - kappa d) (inner lanes turn tighter).
    const double kr = s.route.curvature(ego.u + ds);
    const double k = std::abs(kr / std::max(0.2, 1 - kr * ego.offset(ego.u + ds)));
    const double vCurve = k > 1e-4 ? std::sqrt(2.0 / k) : 1e9;
    v0 = std::min(v0, std::sqrt(vCurve * vCurve + 2 * 1.5 * ds));
  }
  return v0;
}

// Jerk limits keep the expert inside NAVSIM's comfort bounds (lon jerk < 4.13 m/s^3) unless
// braking; then one step along its offset path, and its yaw rate.
void drive(SimState& s, double aCmd, double dt) {
  Ego& ego = s.ego;
  const double jerkUp = 3.0 * dt, jerkDown = (aCmd < -2.5 ? 12.0 : 4.0) * dt;
  ego.a = std::clamp(aCmd, ego.a - jerkDown, ego.a + jerkUp);
  const double vNew = std::max(0.0, ego.v + ego.a * dt);
  if (vNew == 0.0 && ego.a < 0) ego.a = ego.v > 0 ? -ego.v / dt : 0.0;
  const double ds = 0.5 * (ego.v + vNew) * dt;
  ego.v = vNew;
  {
    const double d = ego.offset(ego.u), k = s.route.curvature(ego.u);
    const double dd = (ego.offset(ego.u + 0.25) - ego.offset(ego.u - 0.25)) / 0.5;
    ego.u += ds / std::max(0.2, std::hypot(1 - k * d, dd));
  }
  const double newHeading = ego.pose(s.route).heading;
  s.egoYawRate = wrapAngle(newHeading - s.egoPrevHeading) / dt;
  s.egoPrevHeading = newHeading;
}

}  // namespace

void stepExpert(SimState& s, const std::vector<Obstacle>& obstacles, double t, double dt) {
  const Ego& ego = s.ego;
  const double horizon = std::max(60.0, ego.v * 6.0);
  Leader lead = egoLeader(s, obstacles, horizon);
  const bool nearJunction = nearAnyJunction(s.net, ego.u, 45, 5);
  const bool inLaneChange = ego.lcU1 > ego.u;
  if (ego.overtaking && !inLaneChange) returnFromOvertake(s, obstacles, horizon, lead);
  if (!inLaneChange && !ego.overtaking && lead.obs && lead.obs->isStatic && lead.gap < 55 &&
      !nearJunction)
    avoidBlockage(s, obstacles, horizon, lead);
  approachJunctions(s, t, lead);
  const double v0 = curveSpeed(s);
  const bool staticLead = lead.obs && lead.obs->isStatic;
  drive(s, idm(ego.v, v0, lead.gap, lead.vLead, staticLead ? kEgoIdmStatic : kEgoIdm), dt);
}

}  // namespace td::engine::world::sim
