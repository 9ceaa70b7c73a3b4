// The other road users of a simulated log: IDM car following, leaders found on a road user's own
// reference, the junction rules every road user keeps (signals, yielding, holds), cut-ins, sudden
// stops and pedestrians walking or crossing.
#include <algorithm>
#include <cmath>

#include "engine/world/sim_state.hpp"

namespace td::engine::world::sim {
namespace {

constexpr IdmParams kCarIdm{1.8, 2.5, 1.4, 2.5, -8.0};

// Longitudinal / lateral half extents of a box with heading `heading` seen from direction `h`.
void extents(const Obstacle& o, double heading, double h, double& lon, double& lat) {
  const double phi = heading - h;
  lon = std::abs(o.length / 2 * std::cos(phi)) + std::abs(o.width / 2 * std::sin(phi));
  lat = std::abs(o.length / 2 * std::sin(phi)) + std::abs(o.width / 2 * std::cos(phi));
}

std::array<Pose2, 3> straightAhead(const Pose2& p, const Vec2& vel) {
  std::array<Pose2, 3> out;
  for (int k = 1; k <= 3; ++k)
    out[static_cast<size_t>(k - 1)] = Pose2(p.x + k * vel.x(), p.y + k * vel.y(), p.heading);
  return out;
}

// Whether the ego is close enough to a junction that yielding traffic waits for it.
bool egoApproaching(const SimState& s, size_t ji) {
  const auto& j = s.net.junctions[ji];
  return s.ego.u + EgoVehicle::kFrontLength > j.uEntry - 70.0 && !s.ego.cleared(j);
}

// A cut-in starts only into a free gap (ahead of the ego by a margin, nobody else beside); else
// it waits, and after t = 12 s it is called off.
void gateCutIn(const SimState& s, Vehicle& v, double t, double dt) {
  if (!(v.lcT0 >= 0 && t >= v.lcT0 && t < v.lcT0 + dt)) return;
  const double w = s.net.laneWidth;
  bool free = (v.u - v.length / 2) - (s.ego.u + EgoVehicle::kFrontLength) > 9.0;
  for (const auto& o : s.vehicles)
    if (&o != &v && o.alive && o.ref == v.ref && o.dir == v.dir && std::abs(o.d - v.lcD1) < w / 2 &&
        std::abs(o.u - v.u) < 20.0)
      free = false;
  if (!free) {
    if (t < 12.0) {
      v.lcT0 += dt, v.lcT1 += dt;
    } else {
      v.lcT0 = v.lcT1 = -1;
    }
  }
}

// Junction rules: signals, yielding to the ego, and never entering while a conflicting road user
// holds the junction. Only the next junction on its path matters; a stop there becomes the leader
// `l` when it is nearer.
void keepJunctionRules(SimState& s, Vehicle& v, double t, Leader& l) {
  v.holding = false;
  for (auto& pass : v.passes) {
    if (pass.done) continue;
    const size_t ji = static_cast<size_t>(pass.junction);
    const auto& j = s.net.junctions[ji];
    const double g = (pass.stopU - v.u) * v.dir - v.length / 2;
    const double past = (v.u - pass.exitU) * v.dir - v.length / 2;
    if (past > 0) {
      pass.done = true;
      releaseJunction(s, ji, &v);
      continue;
    }
    const bool held = holdsJunction(s, ji, &v);
    if (g < -0.5) {
      // Inside or committed (also a car that starts in the junction): it holds it.
      if (!held) s.holds[ji].push_back({&v, pass.routeAxis, v.dir});
      break;
    }
    if (g > 60.0) break;
    const auto light = j.signal(pass.routeAxis, t);
    const bool canStop = g > v.v * v.v / (2 * 3.0) + 0.5;
    bool stop = false;
    if (held) {
      if (j.signalized && light != data::TrafficLightStatus::kGreen && canStop) {
        releaseJunction(s, ji, &v);
        stop = true;
      }
    } else {
      if (j.signalized && (light == data::TrafficLightStatus::kRed ||
                           (light == data::TrafficLightStatus::kYellow && canStop)))
        stop = true;
      // Yielding to the ego: at unsignalised junctions, and where the route turns also the
      // oncoming traffic that shares the ego's green (it waits instead of sweeping the corner
      // with the ego).
      if ((!j.signalized || pass.routeAxis) && v.yields &&
          conflicts(s.net, ji, pass.routeAxis, v.dir, true, 1) && egoApproaching(s, ji))
        stop = true;
      if (conflictingHold(s, ji, &v, pass.routeAxis, v.dir)) stop = true;
      if (!stop && g < v.v * v.v / (2 * 2.5) + 4.0)
        s.holds[ji].push_back({&v, pass.routeAxis, v.dir});
    }
    if (stop) {
      v.holding = true;
      if (g < l.gap) l = {std::max(g, 0.05), 0.0, nullptr};
    }
    break;
  }
}

void stepVehicle(SimState& s, Vehicle& v, const std::vector<Obstacle>& obstacles, double t,
                 double dt) {
  if (v.parked) {
    if (v.releaseT < 0 || t < v.releaseT) return;
    v.parked = false;  // the queue moves off
  }
  gateCutIn(s, v, t, dt);
  v.d = v.offsetAt(t);
  Leader l = findLeader(
      *v.ref, v.dir, v.u, [&](double) { return v.d; }, v.length / 2, v.width / 2,
      std::max(40.0, v.v * 5.0), obstacles, &v);
  v.blocked = l.obs && l.obs->isStatic && v.v < 0.2 && l.gap < 8.0;
  keepJunctionRules(s, v, t, l);
  double vd = v.vDesired;
  for (double ds2 = 0; ds2 < 50; ds2 += 2.5) {
    const double k = std::abs(v.ref->curvature(v.u + v.dir * ds2));
    if (k > 1e-4) vd = std::min(vd, std::sqrt(2.5 / k + 2 * 2.0 * ds2));
  }
  v.a = idm(v.v, vd, l.gap, l.vLead, kCarIdm);
  // Sudden stop: brake hard to a standstill, wait, then drive on.
  if (v.brakeT >= 0 && t >= v.brakeT) {
    if (v.stoppedAt < 0) {
      v.a = std::min(v.a, -v.brakeDecel);
      if (v.v + v.a * dt <= 0.0) v.stoppedAt = t;
    } else if (t < v.stoppedAt + v.brakeHold) {
      v.a = std::min(v.a, 0.0);
      v.v = 0.0;
    }
  }
  const double vn = std::max(0.0, v.v + v.a * dt);
  v.u += v.dir * 0.5 * (v.v + vn) * dt;
  v.v = vn;
  if (v.u < 0 || v.u > v.ref->length()) {
    v.alive = false;
    for (size_t ji = 0; ji < s.holds.size(); ++ji) releaseJunction(s, ji, &v);
  }
}

// A crossing pedestrian steps out when the ego's distance suits its behaviour (mode).
void triggerCrossing(const Ego& ego, Pedestrian& p) {
  const double dist = p.crossU - ego.u - EgoVehicle::kFrontLength;
  const double vv = ego.v * ego.v;
  if (p.mode == 0 && ego.u >= p.triggerU) {
    // Steps out only while the ego can still stop comfortably.
    if (dist > vv / 5.0 + 8.0 || dist < -5.0) p.phase = 1;
  } else if (p.mode == 1) {
    if (dist < -5.0) p.phase = 1;  // waits until the ego has passed
  } else if (p.mode == 2) {
    // Steps out late: the ego needs a firm stop (about 2.5-3 m/s^2), never an impossible one.
    if ((dist < vv / 5.0 + 7.0 && dist > vv / 6.0 + 4.0) || dist < -5.0) p.phase = 1;
  }
}

}  // namespace

double idm(double v, double v0, double gap, double vLead, const IdmParams& p) {
  double acc = p.aMax * (1.0 - std::pow(std::max(v, 0.0) / std::max(v0, 0.1), 4));
  if (gap < 1e8) {
    const double sStar =
        p.s0 + std::max(0.0, v * p.T + v * (v - vLead) / (2 * std::sqrt(p.aMax * p.b)));
    acc -= p.aMax * std::pow(sStar / std::max(gap, 0.05), 2);
  }
  return std::clamp(acc, p.aMin, p.aMax);
}

Leader findLeader(const Polyline& ref, int dir, double u,
                  const std::function<double(double)>& offsetAt, double front, double halfWidth,
                  double horizon, const std::vector<Obstacle>& obstacles, const void* self) {
  Leader best;
  const double hDir = dir < 0 ? kPi : 0.0;
  const double uLo = dir > 0 ? u - 2 : u - horizon, uHi = dir > 0 ? u + horizon : u + 2;
  const Vec2 here = ref.offsetPoint(u, offsetAt(u));
  for (const auto& o : obstacles) {
    if (o.self == self) continue;
    if ((o.pose.position() - here).squaredNorm() > (horizon + 10) * (horizon + 10)) continue;
    const bool moving = o.vel.squaredNorm() > 0.04;
    for (int k = 0; k <= 3; ++k) {
      const double tau = k;
      if (tau > 0 && !moving) break;
      const Pose2& pose = k == 0 ? o.pose : o.predicted[static_cast<size_t>(k - 1)];
      const Vec2 p = pose.position();
      const auto pr = ref.project(p, uLo, uHi);
      const double ahead = (pr.first - u) * dir;
      if (ahead < 0 || ahead > horizon) continue;
      double lon, lat;
      extents(o, pose.heading, ref.heading(pr.first) + hDir, lon, lat);
      const double latOff = std::abs(pr.second - offsetAt(pr.first));
      if (latOff > halfWidth + lat + 0.35) continue;
      const double gap = ahead - front - lon;
      if (gap < -front - lon) continue;  // behind us already
      const Vec2 t(std::cos(ref.heading(pr.first) + hDir), std::sin(ref.heading(pr.first) + hDir));
      const double vAlong = tau > 0 ? 0.0 : std::max(0.0, o.vel.dot(t));
      if (gap < best.gap) best = {gap, vAlong, &o};
      break;
    }
  }
  return best;
}

bool nearAnyJunction(const RoadNetwork& net, double u, double before, double after) {
  for (const auto& j : net.junctions)
    if (u > j.uEntry - before && u < j.uExit + after) return true;
  return false;
}

bool conflicts(const RoadNetwork& net, size_t ji, bool axisA, int dirA, bool axisB, int dirB) {
  // Cross vs route always; route vs oncoming only where the route turns (their paths share
  // the corner); the two directions of one road stay in their lanes.
  if (axisA != axisB) return true;
  return axisA && dirA != dirB && net.junctions[ji].turn != 0;
}

bool conflictingHold(const SimState& s, size_t ji, const void* who, bool axis, int dir) {
  for (const auto& hd : s.holds[ji])
    if (hd.who != who && conflicts(s.net, ji, axis, dir, hd.routeAxis, hd.dir)) return true;
  return false;
}

bool holdsJunction(const SimState& s, size_t ji, const void* who) {
  for (const auto& hd : s.holds[ji])
    if (hd.who == who) return true;
  return false;
}

void releaseJunction(SimState& s, size_t ji, const void* who) {
  auto& hv = s.holds[ji];
  hv.erase(
      std::remove_if(hv.begin(), hv.end(), [&](const JunctionHold& x) { return x.who == who; }),
      hv.end());
}

void assignJunctionPasses(SimState& s) {
  // Route vehicles cross every route junction, cross-road vehicles their own junction, inbound
  // only.
  const auto& junctions = s.net.junctions;
  for (auto& v : s.vehicles) {
    if (v.ref == &s.route) {
      for (size_t ji = 0; ji < junctions.size(); ++ji) {
        const auto& j = junctions[ji];
        JunctionPass pass{static_cast<int>(ji), v.dir > 0 ? j.uEntry - 1.0 : j.uExit + 1.0,
                          v.dir > 0 ? j.uExit + 1.0 : j.uEntry - 1.0, true, false};
        v.passes.push_back(pass);
      }
      if (v.dir < 0) std::reverse(v.passes.begin(), v.passes.end());
    } else {
      for (size_t ji = 0; ji < junctions.size(); ++ji) {
        const auto& j = junctions[ji];
        if (v.ref != &j.cross) continue;
        const double L = j.crossArmLength, h = j.halfSize;
        v.passes.push_back({static_cast<int>(ji), v.dir > 0 ? L - 1.0 : L + 2 * h + 1.0,
                            v.dir > 0 ? L + 2 * h + 1.0 : L - 1.0, false, false});
      }
    }
  }
}

void takeStartingHolds(SimState& s) {
  // Vehicles that start inside a junction (or past its stop line) hold it from the first step.
  for (auto& v : s.vehicles) {
    if (v.parked) continue;
    for (const auto& pass : v.passes) {
      const double g = (pass.stopU - v.u) * v.dir - v.length / 2;
      const double past = (v.u - pass.exitU) * v.dir - v.length / 2;
      if (g < -0.5 && past <= 0)
        s.holds[static_cast<size_t>(pass.junction)].push_back({&v, pass.routeAxis, v.dir});
    }
  }
}

std::vector<Obstacle> observeObstacles(const SimState& s, double t, const Pose2& egoPose) {
  std::vector<Obstacle> obstacles;
  const Ego& ego = s.ego;
  const Polyline& route = s.route;
  {
    // The ego on its own path (its lane offset along the route).
    std::array<Pose2, 3> pred;
    for (int k = 1; k <= 3; ++k) {
      const double uu = ego.u + ego.v * k;
      const Vec2 p = route.offsetPoint(uu, ego.offset(uu));
      pred[static_cast<size_t>(k - 1)] = EgoVehicle::center(Pose2(p.x(), p.y(), route.heading(uu)));
    }
    obstacles.push_back({EgoVehicle::center(egoPose), EgoVehicle::kLength, EgoVehicle::kWidth,
                         Vec2(std::cos(egoPose.heading), std::sin(egoPose.heading)) * ego.v, false,
                         false, &ego, pred});
  }
  for (const auto& v : s.vehicles)
    if (v.alive) {
      const Pose2 p = v.pose();
      std::array<Pose2, 3> pred;
      for (int k = 1; k <= 3; ++k) {
        // Along its reference at its speed, with the lateral move it is making (cut-ins).
        const double uu = v.u + v.dir * v.v * k;
        pred[static_cast<size_t>(k - 1)] = v.poseAt(uu, v.offsetAt(t + k));
      }
      obstacles.push_back({p, v.length, v.width,
                           Vec2(std::cos(p.heading), std::sin(p.heading)) * v.v,
                           v.parked || v.blocked, false, &v, pred});
    }
  for (const auto& p : s.peds)
    obstacles.push_back({Pose2(p.pos.x(), p.pos.y(), p.heading), 0.6, 0.6, p.vel, false, true, &p,
                         straightAhead(Pose2(p.pos.x(), p.pos.y(), p.heading), p.vel)});
  for (const auto& st : s.statics)
    obstacles.push_back({st.pose, st.length, st.width, Vec2(0, 0), true, false, &st,
                         straightAhead(st.pose, Vec2(0, 0))});
  return obstacles;
}

void stepVehicles(SimState& s, const std::vector<Obstacle>& obstacles, double t, double dt) {
  for (auto& v : s.vehicles)
    if (v.alive) stepVehicle(s, v, obstacles, t, dt);
}

void stepPedestrians(SimState& s, double dt) {
  for (auto& p : s.peds) {
    if (p.phase == 0 && p.triggerU >= 0) triggerCrossing(s.ego, p);
    p.vel = Vec2(0, 0);
    if (p.phase == 1 || p.phase == 2) {
      const Vec2 goal = p.phase == 1 ? p.target : p.afterTarget;
      const Vec2 delta = goal - p.pos;
      const double dist = delta.norm();
      if (dist < 0.05) {
        p.phase = p.phase == 1 ? 2 : 3;
      } else {
        const double stepLen = std::min(dist, p.speed * dt);
        p.vel = delta / dist * p.speed;
        p.pos += delta / dist * stepLen;
        p.heading = std::atan2(delta.y(), delta.x());
      }
    }
  }
}

}  // namespace td::engine::world::sim
