// IDM traffic + expert ego simulation (10 Hz) recorded at 2 Hz. Every road user that moves does so
// along a reference polyline (route road or a junction's cross road) at a lateral offset; leaders
// are found by projecting every other object (now and constant-velocity predicted) onto that
// reference.
#include "engine/world/simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "engine/core/rng.hpp"

namespace td::engine::world {
namespace {

using data::AgentType;

// One junction on a road user's path: it enters when its front passes stopU and has left when its
// rear passes exitU (arc lengths on its own reference, in its driving direction).
struct JunctionPass {
  int junction = -1;
  double stopU = 0, exitU = 0;
  bool routeAxis = true;  // moves along the route road (forward or oncoming), else the cross road
  bool done = false;
};

// Who holds a junction: road users inside it or committed to crossing it. Conflicting movements
// never hold one junction together (this is what keeps agents from meeting inside junctions).
struct JunctionHold {
  const void* who;
  bool routeAxis;
  int dir;
};

struct Vehicle {
  std::string track;
  const Polyline* ref = nullptr;
  int dir = 1;
  double d = 0, u = 0, v = 0, a = 0, vDesired = 10;
  double length = 4.6, width = 1.9, height = 1.6;
  Rgb color;
  bool parked = false;    // parked or broken down: does not move (until releaseT, if set)
  double releaseT = -1;   // a queued car that moves off at this time (< 0: stays parked)
  // At an unsignalised junction: waits at the stop line while the ego approaches (yields) or
  // drives through whenever the junction is free of conflicting traffic (does not yield).
  bool yields = true;
  // Sudden stop: at brakeT it brakes at brakeDecel to a standstill, waits brakeHold s, drives on.
  double brakeT = -1, brakeDecel = 0, brakeHold = 0, stoppedAt = -1;
  // Lateral move (a cut-in): offset lcD0 -> lcD1 over [lcT0, lcT1].
  double lcT0 = -1, lcT1 = -1, lcD0 = 0, lcD1 = 0;
  std::vector<JunctionPass> passes;  // junctions on its path, in driving order
  bool holding = false;              // stopped at a stop line by a junction rule this step
  bool blocked = false;  // standing behind a standing obstacle it cannot pass: itself a blockage
  bool alive = true;
  double offsetAt(double t) const {
    if (lcT0 < 0 || t <= lcT0) return lcT0 < 0 ? d : lcD0;
    if (t >= lcT1) return lcD1;
    const double x = (t - lcT0) / (lcT1 - lcT0);
    return lcD0 + (lcD1 - lcD0) * x * x * x * (10 - 15 * x + 6 * x * x);
  }
  Pose2 poseAt(double uu, double dd) const {
    const Vec2 p = ref->offsetPoint(uu, dd);
    return Pose2(p.x(), p.y(), wrapAngle(ref->heading(uu) + (dir < 0 ? kPi : 0.0)));
  }
  Pose2 pose() const { return poseAt(u, d); }
};

struct Pedestrian {
  std::string track;
  Vec2 pos{0, 0}, target{0, 0}, afterTarget{0, 0};
  double speed = 1.3;
  double triggerU =
      -1;  // starts crossing when the ego's route position passes this (<0: walks now)
  double crossU = 0;
  int phase = 0;  // 0 waiting, 1 walking to target, 2 walking to afterTarget, 3 standing
  // Crossing behaviour: 0 steps out early (the ego can stop comfortably), 1 waits at the kerb until
  // the ego has passed, 2 steps out late (the ego must brake firmly).
  int mode = 0;
  Vec2 vel{0, 0};
  double heading = 0;
};

struct StaticObject {
  std::string track;
  AgentType type = AgentType::kTrafficCone;
  Pose2 pose;
  double length = 0.4, width = 0.4, height = 0.7;
};

// An obstacle as seen by a follower: its box and velocity.
struct Obstacle {
  Pose2 pose;
  double length, width;
  Vec2 vel;
  bool isStatic;  // parked vehicle / cone / barrier: the ego may change lane around it
  bool pedestrian;
  const void* self;
  // Where it will be 1, 2, 3 s from now. Road users follow their lane (a vehicle on a curve stays
  // on the curve), so vehicles are predicted along their reference; a straight-line prediction of
  // oncoming traffic in a bend or junction cuts across the ego's lane and made it brake for nobody.
  // Pedestrians walk straight: constant velocity.
  std::array<Pose2, 3> predicted{};
};

struct Ego {
  int lane = 0;
  double u = 15, v = 8, a = 0;
  double d0 = 0, d1 = 0, lcU0 = -1, lcU1 = -1;  // lane change: offset d0 -> d1 over [lcU0, lcU1]
  bool overtaking = false;  // in the oncoming lane, passing a blockage on a one-lane road
  double passU = 0;         // route arc length the rear axle must pass before returning
  double offset(double uu) const {
    if (lcU1 < 0 || uu >= lcU1) return d1;
    if (uu <= lcU0) return d0;
    const double t = (uu - lcU0) / (lcU1 - lcU0);
    return d0 +
           (d1 - d0) * t * t * t * (10 - 15 * t + 6 * t * t);  // smootherstep: continuous curvature
  }
};

struct IdmParams {
  double aMax, b, T, s0, aMin;
};

double idm(double v, double v0, double gap, double vLead, const IdmParams& p) {
  double acc = p.aMax * (1.0 - std::pow(std::max(v, 0.0) / std::max(v0, 0.1), 4));
  if (gap < 1e8) {
    const double sStar =
        p.s0 + std::max(0.0, v * p.T + v * (v - vLead) / (2 * std::sqrt(p.aMax * p.b)));
    acc -= p.aMax * std::pow(sStar / std::max(gap, 0.05), 2);
  }
  return std::clamp(acc, p.aMin, p.aMax);
}

// Longitudinal / lateral half extents of a box with heading `heading` seen from direction `h`.
void extents(const Obstacle& o, double heading, double h, double& lon, double& lat) {
  const double phi = heading - h;
  lon = std::abs(o.length / 2 * std::cos(phi)) + std::abs(o.width / 2 * std::sin(phi));
  lat = std::abs(o.length / 2 * std::sin(phi)) + std::abs(o.width / 2 * std::cos(phi));
}

struct Leader {
  double gap = 1e9, vLead = 0;
  const Obstacle* obs = nullptr;
};

// The closest obstacle whose (current or predicted) footprint enters the follower's corridor.
// offsetAt(u) gives the follower's lateral offset on `ref`; front/halfWidth its own extents.
template <class OffsetFn>
Leader findLeader(const Polyline& ref, int dir, double u, OffsetFn offsetAt, double front,
                  double halfWidth, double horizon, const std::vector<Obstacle>& obstacles,
                  const void* self) {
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

}  // namespace

data::DrivingCommand commandFromLateral(double lat) {
  if (lat >= 2.0) return data::DrivingCommand::kLeft;
  if (lat <= -2.0) return data::DrivingCommand::kRight;
  return data::DrivingCommand::kForward;
}

Scenario drawScenario(Rng& rng) {
  // Weights (docs/data-format.md): the events a blind plan gets wrong (lights, braking leads,
  // cut-ins, gaps, pedestrians, blockages) make up most of the mix.
  static const double kWeights[kNumScenarios] = {0.05, 0.07, 0.05, 0.04, 0.06, 0.06, 0.05, 0.09,
                                                 0.06, 0.12, 0.08, 0.08, 0.07, 0.07, 0.05};
  double r = rng.uniform(), acc = 0;
  for (int i = 0; i < kNumScenarios; ++i) {
    acc += kWeights[i];
    if (r < acc) return static_cast<Scenario>(i);
  }
  return Scenario::kFollow;
}

WorldSnapshot SimulatedLog::snapshot(size_t frame) const {
  WorldSnapshot s = net.scenery;
  const auto& d = dynamics.at(frame);
  s.boxes.insert(s.boxes.end(), d.boxes.begin(), d.boxes.end());
  s.spheres.insert(s.spheres.end(), d.spheres.begin(), d.spheres.end());
  return s;
}

SimulatedLog simulateLog(const WorldParams& params, Scenario scenario, uint64_t seed,
                         const std::string& name) {
  Rng rng(seed);
  SimulatedLog out;
  RoadParams rp;
  rp.scenario = scenario;
  rp.minLength = 15 + 16.0 * params.duration + 120;
  out.net = generateRoadNetwork(rp, rng);
  RoadNetwork& net = out.net;
  const Polyline& route = net.route;
  const double hw = net.halfWidth(), w = net.laneWidth, kb = net.kerbOffset();

  std::vector<Vehicle> vehicles;
  std::vector<Pedestrian> peds;
  std::vector<StaticObject> statics;
  int nextTrack = 0;
  auto trackId = [&](const char* kind) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s_%s_%03d", name.c_str(), kind, nextTrack++);
    return std::string(buf);
  };
  const std::vector<Rgb> carColors = {{200, 30, 30}, {30, 60, 160},   {230, 230, 230},
                                      {30, 30, 30},  {130, 130, 135}, {200, 170, 40},
                                      {40, 120, 60}, {170, 90, 30},   {90, 150, 200}};
  auto newCar = [&](const Polyline* ref, int dir, int lane, double u, double v) {
    Vehicle c;
    c.track = trackId("veh");
    c.ref = ref, c.dir = dir, c.d = -dir * (lane + 0.5) * w, c.u = u;
    const bool truck = rng.bernoulli(0.12);
    c.length = truck ? rng.uniform(7, 10) : rng.uniform(4.2, 5.0);
    c.width = truck ? 2.5 : rng.uniform(1.8, 2.0);
    c.height = truck ? rng.uniform(3.0, 3.6) : rng.uniform(1.45, 1.8);
    c.color = carColors[static_cast<size_t>(
        rng.uniformInt(0, static_cast<int64_t>(carColors.size()) - 1))];
    c.vDesired = rng.uniform(0.7, 1.05) * net.speedLimit;
    c.v = v;
    return c;
  };
  // Occupied intervals per (ref, dir, lane) to keep spawns apart.
  auto farFromOthers = [&](const Pose2& p, double margin) {
    for (const auto& v : vehicles)
      if ((v.pose().position() - p.position()).norm() < margin) return false;
    return true;
  };

  // ---- the ego and the scenario's key actors
  // ---------------------------------------------------------
  Ego ego;
  ego.lane = static_cast<int>(rng.uniformInt(0, net.lanes - 1));
  ego.v = rng.uniform(6.0, 10.0);
  const double egoU0 = 15.0;
  ego.u = egoU0;
  const Pose2 egoStart(route.offsetPoint(egoU0, net.laneOffset(ego.lane, 1)).x(),
                       route.offsetPoint(egoU0, net.laneOffset(ego.lane, 1)).y(),
                       route.heading(egoU0));
  (void)egoStart;

  // A crossing pedestrian at route arc length crossU with one of the three behaviours, a zebra
  // crossing under it.
  auto crossingPedestrian = [&](double crossU, int mode) {
    Pedestrian p;
    p.track = trackId("ped");
    p.crossU = crossU;
    p.mode = mode;
    const double side = rng.bernoulli(0.5) ? -1.0 : 1.0;
    p.pos = route.offsetPoint(p.crossU, side * (kb + (mode == 0 ? 1.2 : 0.4)));
    p.target = route.offsetPoint(p.crossU, -side * (kb + 1.2));
    p.afterTarget = route.offsetPoint(p.crossU + 30, -side * (kb + 1.5));
    p.speed = rng.uniform(1.1, 1.6) * (mode == 2 ? 1.25 : 1.0);
    p.triggerU = p.crossU - rng.uniform(28, 42);
    p.heading = route.heading(p.crossU) - side * kPi / 2;
    peds.push_back(p);
    for (double lat = -kb + 0.5; lat < kb - 0.4; lat += 1.0) {
      const Pose2 c(route.offsetPoint(p.crossU, lat).x(), route.offsetPoint(p.crossU, lat).y(),
                    route.heading(p.crossU));
      net.scenery.ground.push_back({{c.apply({-1.5, -0.25}), c.apply({1.5, -0.25}),
                                     c.apply({1.5, 0.25}), c.apply({-1.5, 0.25})},
                                    {235, 235, 235},
                                    4});
    }
  };
  auto nearAnyJunction = [&](double u, double before, double after) {
    for (const auto& j : net.junctions)
      if (u > j.uEntry - before && u < j.uExit + after) return true;
    return false;
  };
  auto pedestrianMode = [&]() {
    const double r = rng.uniform();
    return r < 0.4 ? 0 : (r < 0.7 ? 1 : 2);
  };
  // A lead that brakes hard without warning at a random moment, waits, and drives on.
  auto suddenBrake = [&](Vehicle& c) {
    c.brakeT = rng.uniform(2.0, 11.0);
    c.brakeDecel = rng.uniform(3.0, 5.0);
    c.brakeHold = rng.uniform(1.5, 5.0);
  };

  if (scenario == Scenario::kFollow || scenario == Scenario::kLeadBrake) {
    auto lead = newCar(&route, 1, ego.lane, egoU0 + rng.uniform(18, 30), ego.v);
    lead.vDesired = scenario == Scenario::kFollow ? rng.uniform(4.0, 7.5) : rng.uniform(8.0, 12.0);
    if (scenario == Scenario::kLeadBrake || rng.bernoulli(0.4)) suddenBrake(lead);
    vehicles.push_back(lead);
  } else if (scenario == Scenario::kCutIn) {
    // The cutter drives next to the ego, a little ahead, and moves into the ego's lane.
    const int side = ego.lane == 0 ? 1 : (ego.lane == net.lanes - 1 ? -1 : (rng.bernoulli(0.5) ? 1 : -1));
    auto c = newCar(&route, 1, ego.lane + side, egoU0 + rng.uniform(14, 24), ego.v * rng.uniform(0.95, 1.1));
    c.vDesired = std::max(c.v, rng.uniform(7.0, 10.0));
    c.lcT0 = rng.uniform(1.5, 8.0);
    c.lcT1 = c.lcT0 + rng.uniform(2.5, 3.5);
    c.lcD0 = c.d, c.lcD1 = net.laneOffset(ego.lane, 1);
    if (rng.bernoulli(0.3)) {
      suddenBrake(c);
      c.brakeT = c.lcT1 + rng.uniform(1.0, 4.0);
    }
    vehicles.push_back(c);
  } else if (scenario == Scenario::kRedLightStart) {
    // The light is red from the start and turns green 2-9 s in; queued cars (if the stop line is
    // further ahead) wait in front of the ego.
    auto& j = net.junctions.front();
    const double tGreen = rng.uniform(2.0, 9.0);
    j.greenCross = std::max(j.greenCross, tGreen);
    j.signalOffset = j.cycle() - tGreen;
    ego.v = 0.0;
    double u = j.uEntry - 1.0 - 0.3;  // front of the first queued car at the stop line
    while (u - 4.6 - 6.0 > egoU0 + EgoVehicle::kFrontLength) {
      auto c = newCar(&route, 1, ego.lane, 0.0, 0.0);
      c.u = u - c.length / 2;
      if (c.u - c.length / 2 - 2.0 < egoU0 + EgoVehicle::kFrontLength) break;
      vehicles.push_back(c);
      u = c.u - c.length / 2 - rng.uniform(2.0, 3.0);
    }
  } else if (scenario == Scenario::kOvertake) {
    // A broken-down car (or two) in the only forward lane, warning cones behind it.
    auto car = newCar(&route, 1, 0, egoU0 + rng.uniform(50, 80), 0.0);
    car.parked = true;
    car.d += rng.uniform(-0.2, 0.3);
    vehicles.push_back(car);
    if (rng.bernoulli(0.3)) {
      auto second = newCar(&route, 1, 0, car.u + car.length / 2 + rng.uniform(2.0, 4.0) + 2.3, 0.0);
      second.parked = true;
      vehicles.push_back(second);
    }
    StaticObject cone;
    cone.track = trackId("cone");
    const double uc = car.u - car.length / 2 - 3.0;
    const Vec2 q = route.offsetPoint(uc, car.d);
    cone.pose = Pose2(q.x(), q.y(), route.heading(uc));
    statics.push_back(cone);
  } else if (scenario == Scenario::kStoppedVehicle) {
    const int lane = net.lanes == 1 ? 0 : static_cast<int>(rng.uniformInt(0, net.lanes - 1));
    if (rng.bernoulli(0.7)) ego.lane = lane;
    auto car = newCar(&route, 1, lane, egoU0 + rng.uniform(45, 75), 0.0);
    car.parked = true;
    // Sometimes it is a car waiting in the lane that moves off (the ego stopped behind it restarts).
    const bool movesOff = rng.bernoulli(0.4);
    if (movesOff) car.releaseT = rng.uniform(6.0, 13.0);
    vehicles.push_back(car);
    for (int i = 1; i <= (movesOff ? 0 : 2); ++i) {
      StaticObject cone;
      cone.track = trackId("cone");
      const double u = car.u - car.length / 2 - 4.0 * i;
      const Vec2 p = route.offsetPoint(u, car.d + rng.uniform(-0.3, 0.3));
      cone.pose = Pose2(p.x(), p.y(), route.heading(u));
      statics.push_back(cone);
    }
  } else if (scenario == Scenario::kParkedBlockage) {
    ego.lane = net.lanes - 1;
    double u = egoU0 + rng.uniform(45, 70);
    const int n = static_cast<int>(rng.uniformInt(1, 3));
    for (int i = 0; i < n; ++i) {
      auto car = newCar(&route, 1, net.lanes - 1, u, 0.0);
      car.parked = true;
      car.d = -(kb - car.width / 2 - 0.15);  // against the kerb, sticking ~1 m into the lane
      vehicles.push_back(car);
      u += car.length + rng.uniform(1.0, 3.0);
    }
    StaticObject barrier;
    barrier.track = trackId("barrier");
    barrier.type = AgentType::kBarrier;
    const double ub = egoU0 + 40;
    const Vec2 p = route.offsetPoint(ub, -(hw - 0.5));
    barrier.pose = Pose2(p.x(), p.y(), route.heading(ub) + kPi / 2);
    barrier.length = 1.5, barrier.width = 0.4, barrier.height = 1.0;
    (void)
        barrier;  // a barrier at the curb would block the whole lane on narrow roads: cones instead
    for (int i = 0; i < 3; ++i) {
      StaticObject cone;
      cone.track = trackId("cone");
      const double uc = egoU0 + 40 + 3.0 * i;
      const Vec2 q = route.offsetPoint(uc, -(hw - 0.4 - 0.3 * i));
      cone.pose = Pose2(q.x(), q.y(), route.heading(uc));
      statics.push_back(cone);
    }
  } else if (scenario == Scenario::kPedestrian) {
    crossingPedestrian(egoU0 + rng.uniform(50, 75), pedestrianMode());
  }
  // A second event further along: another crossing pedestrian.
  if (scenario != Scenario::kPedestrian && scenario != Scenario::kRedLightStart && rng.bernoulli(0.35)) {
    const double u = egoU0 + rng.uniform(95, 150);
    if (!nearAnyJunction(u, 40, 30) && u < route.length() - 80) crossingPedestrian(u, pedestrianMode());
  }

  // ---- background traffic
  // ---------------------------------------------------------------------------
  // Forward traffic starts beyond a scenario's standing obstacles: a background car stuck behind
  // a blockage (it never changes lanes) would wall the ego in behind it.
  double clearFrom = egoU0;
  for (const auto& v : vehicles)
    if (v.parked && v.ref == &route) clearFrom = std::max(clearFrom, v.u + 15.0);
  for (const auto& st : statics) clearFrom = std::max(clearFrom, route.project(st.pose.position()).first + 15.0);
  for (int k = 0; k < net.lanes; ++k) {
    double u = std::max(egoU0 + rng.uniform(25, 60), clearFrom);
    while (u < route.length() - 40) {
      if (rng.bernoulli(0.5)) {
        auto c = newCar(&route, 1, k, u, rng.uniform(6, 10));
        if (farFromOthers(c.pose(), 14)) vehicles.push_back(c);
      }
      u += rng.uniform(35, 90);
    }
    if (rng.bernoulli(0.35)) {
      auto c = newCar(&route, 1, k, egoU0 - rng.uniform(18, 30), ego.v);
      if (farFromOthers(c.pose(), 14)) vehicles.push_back(c);
    }
    u = rng.uniform(10, 50);
    while (u < route.length() - 10) {
      if (rng.bernoulli(0.6)) {
        auto c = newCar(&route, -1, k, u, rng.uniform(7, 11));
        if (farFromOthers(c.pose(), 14)) vehicles.push_back(c);
      }
      // Light oncoming traffic where the ego has to pass through the oncoming lane.
      u += scenario == Scenario::kOvertake ? rng.uniform(90, 220) : rng.uniform(30, 80);
    }
  }
  // Stationary vehicles parked at the curb further along (visual structure, sometimes intruding
  // into the outer lane). Not on one-lane roads: there nobody but the ego could pass them.
  for (double u = egoU0 + rng.uniform(90, 150); net.lanes > 1 && u < route.length() - 60;
       u += rng.uniform(60, 160)) {
    const auto& span = net.spanAt(u);
    bool nearJunction = false;
    for (const auto& j : net.junctions)
      nearJunction = nearJunction || (u > j.uEntry - 25 && u < j.uExit + 25);
    if (span.junction >= 0 || nearJunction) continue;
    auto car = newCar(&route, 1, net.lanes - 1, u, 0.0);
    car.parked = true;
    car.d = -(kb - car.width / 2 - 0.15);
    if (farFromOthers(car.pose(), 12)) vehicles.push_back(car);
  }
  // Cross traffic: cars waiting at the stop lines and, upstream, cars driving towards the
  // junction. At signalised junctions they follow their lights; at the others most yield to the
  // ego, some do not (in unprotected_cross none of the moving ones do).
  for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
    const auto& j = net.junctions[ji];
    const double L = j.crossArmLength, h = j.halfSize;
    const bool unprotected = scenario == Scenario::kUnprotectedCross && ji == 0;
    for (int arm = 0; arm < 2; ++arm) {
      if (!j.crossArmOpen[arm]) continue;
      const int dir = arm == 0 ? 1 : -1;  // inbound direction on the cross reference
      const double stopU = arm == 0 ? L - 1.0 : L + 2 * h + 1.0;
      for (int k = 0; k < net.lanes; ++k) {
        double u = stopU - dir * rng.uniform(2.6, 4.0);
        if (!unprotected && rng.bernoulli(0.6)) {
          for (int q = 0; q < 2 && (dir > 0 ? u > 5 : u < 2 * L + 2 * h - 5); ++q) {
            auto c = newCar(&j.cross, dir, k, u, 0.0);
            c.u = u - dir * c.length / 2;
            c.yields = !rng.bernoulli(0.25);
            vehicles.push_back(c);
            u -= dir * (c.length + rng.uniform(5, 12));
          }
        }
        // Moving cross traffic further up the arm.
        const int moving = unprotected ? static_cast<int>(rng.uniformInt(1, 3))
                                       : (rng.bernoulli(0.5) ? 1 : 0);
        // Unprotected: timed to reach the junction around when the ego does.
        const double vc = rng.uniform(7, 11);
        const double tArrive = (j.uEntry - egoU0 - EgoVehicle::kFrontLength) / std::max(ego.v, 4.0);
        double um = stopU - dir * (unprotected ? std::clamp(vc * tArrive + rng.uniform(-20.0, 15.0), 8.0, L - 10.0)
                                               : rng.uniform(30.0, 70.0));
        for (int q = 0; q < moving; ++q) {
          if (dir > 0 ? um < 5 : um > 2 * L + 2 * h - 5) break;
          auto c = newCar(&j.cross, dir, k, um, vc);
          c.yields = unprotected ? false : !rng.bernoulli(0.3);
          if (farFromOthers(c.pose(), 12)) vehicles.push_back(c);
          um -= dir * rng.uniform(25, 60);
        }
      }
    }
  }
  // Pedestrians strolling on the sidewalks (never entering the road).
  for (int i = 0; i < 4; ++i) {
    Pedestrian p;
    p.track = trackId("ped");
    const double u = rng.uniform(20, route.length() - 40), side = rng.bernoulli(0.5) ? -1.0 : 1.0;
    const double lat = side * (kb + rng.uniform(0.8, 2.2));
    bool nearJunction = false;
    for (const auto& j : net.junctions)
      nearJunction = nearJunction || (u > j.uEntry - 40 && u < j.uExit + 40);
    if (nearJunction) continue;
    p.pos = route.offsetPoint(u, lat);
    p.target = route.offsetPoint(u + (rng.bernoulli(0.5) ? 30 : -30), lat);
    p.afterTarget = p.target;
    p.speed = rng.uniform(0.8, 1.5);
    p.phase = 1;
    peds.push_back(p);
  }

  // ---- simulation
  // ---------------------------------------------------------------------------------
  const double dt = 1.0 / params.simRate;
  const int steps = static_cast<int>(std::round(params.duration * params.simRate));
  const int keepEvery = static_cast<int>(std::round(params.simRate / params.frameRate));
  ego.d0 = ego.d1 = net.laneOffset(ego.lane, 1);
  const IdmParams egoIdm{1.5, 2.0, 1.5, 3.0, -4.0};
  // Behind a standing obstacle the expert stops farther back, leaving room to steer round it.
  const IdmParams egoIdmStatic{1.5, 2.0, 1.5, 9.0, -4.0};
  const IdmParams carIdm{1.8, 2.5, 1.4, 2.5, -8.0};
  double prevHeading = route.heading(ego.u);
  double yawRate = 0;
  auto egoPose = [&]() {
    const double d = ego.offset(ego.u);
    const Vec2 p = route.offsetPoint(ego.u, d);
    const double dd = (ego.offset(ego.u + 0.25) - ego.offset(ego.u - 0.25)) / 0.5;
    const double k = route.curvature(ego.u);
    return Pose2(p.x(), p.y(), wrapAngle(route.heading(ego.u) + std::atan2(dd, 1 - k * d)));
  };
  auto egoCleared = [&](int ji) {
    return ego.u - EgoVehicle::kRearLength > net.junctions[static_cast<size_t>(ji)].uExit + 1.0;
  };

  // Junction passes of every vehicle (route vehicles cross every route junction, cross-road
  // vehicles their own junction, inbound only).
  for (auto& v : vehicles) {
    if (v.ref == &route) {
      for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
        const auto& j = net.junctions[ji];
        JunctionPass pass{static_cast<int>(ji), v.dir > 0 ? j.uEntry - 1.0 : j.uExit + 1.0,
                          v.dir > 0 ? j.uExit + 1.0 : j.uEntry - 1.0, true, false};
        v.passes.push_back(pass);
      }
      if (v.dir < 0) std::reverse(v.passes.begin(), v.passes.end());
    } else {
      for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
        const auto& j = net.junctions[ji];
        if (v.ref != &j.cross) continue;
        const double L = j.crossArmLength, h = j.halfSize;
        v.passes.push_back({static_cast<int>(ji), v.dir > 0 ? L - 1.0 : L + 2 * h + 1.0,
                            v.dir > 0 ? L + 2 * h + 1.0 : L - 1.0, false, false});
      }
    }
  }
  std::vector<std::vector<JunctionHold>> holds(net.junctions.size());
  auto conflicts = [&](size_t ji, bool axisA, int dirA, bool axisB, int dirB) {
    // Cross vs route always; route vs oncoming only where the route turns (their paths share
    // the corner); the two directions of one road stay in their lanes.
    if (axisA != axisB) return true;
    return axisA && dirA != dirB && net.junctions[ji].turn != 0;
  };
  auto conflictingHold = [&](size_t ji, const void* who, bool axis, int dir) {
    for (const auto& hd : holds[ji])
      if (hd.who != who && conflicts(ji, axis, dir, hd.routeAxis, hd.dir)) return true;
    return false;
  };
  auto release = [&](size_t ji, const void* who) {
    auto& hv = holds[ji];
    hv.erase(std::remove_if(hv.begin(), hv.end(), [&](const JunctionHold& x) { return x.who == who; }),
             hv.end());
  };
  auto holdsJunction = [&](size_t ji, const void* who) {
    for (const auto& hd : holds[ji])
      if (hd.who == who) return true;
    return false;
  };
  // Whether the ego is close enough to a junction that yielding traffic waits for it.
  auto egoApproaching = [&](size_t ji) {
    return ego.u + EgoVehicle::kFrontLength > net.junctions[ji].uEntry - 70.0 && !egoCleared(static_cast<int>(ji));
  };
  // Signal heads: one near-side pole per approach and one mast over the far side of the junction.
  struct SignalHead {
    int junction;
    bool routeAxis;
    Pose2 pose;  // head centre on the ground plane, heading = the approach direction
    double z0;   // bottom of the head
  };
  std::vector<SignalHead> heads;
  for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
    const auto& j = net.junctions[ji];
    if (!j.signalized) continue;
    const double h = j.halfSize;
    const Vec2 e(std::cos(j.heading - kPi / 2), std::sin(j.heading - kPi / 2));  // toward the right arm
    struct Approach {
      Vec2 entry;
      double heading;
      bool routeAxis;
    };
    std::vector<Approach> approaches = {
        {route.point(j.uEntry), route.heading(j.uEntry), true},
        {route.point(j.uExit), wrapAngle(route.heading(j.uExit) + kPi), true}};
    if (j.crossArmOpen[0]) approaches.push_back({j.center - h * e, std::atan2(e.y(), e.x()), false});
    if (j.crossArmOpen[1]) approaches.push_back({j.center + h * e, std::atan2(-e.y(), -e.x()), false});
    for (const auto& ap : approaches) {
      const Vec2 fwd(std::cos(ap.heading), std::sin(ap.heading)), right(fwd.y(), -fwd.x());
      // Near side: on the kerb at the stop line, head at 2.4-3.4 m.
      const Vec2 pNear = ap.entry - 1.0 * fwd + right * (kb + 0.8);
      net.scenery.cylinders.push_back({pNear, 0.11, 3.5, 0.0, {70, 72, 76}, 0.6f});
      heads.push_back({static_cast<int>(ji), ap.routeAxis, Pose2(pNear.x(), pNear.y(), ap.heading), 2.4});
      // Far side: a mast arm from the far right corner over the lanes, head at 5.0-6.0 m.
      const Vec2 pFar = ap.entry + (2 * h + 1.5) * fwd + right * (kb + 0.8);
      net.scenery.cylinders.push_back({pFar, 0.14, 6.4, 0.0, {70, 72, 76}, 0.6f});
      // The head hangs over the middle of the approach's lanes.
      const Vec2 pHead = ap.entry + (2 * h + 1.5) * fwd + right * (0.5 * hw);
      const Vec2 armMid = 0.5 * (pFar + pHead);
      Box arm;
      arm.pose = Pose2(armMid.x(), armMid.y(), ap.heading + kPi / 2);
      arm.length = (pFar - pHead).norm() + 0.2, arm.width = 0.15, arm.height = 0.15, arm.z0 = 6.1;
      arm.color = {70, 72, 76}, arm.kind = BoxKind::kOther, arm.lidarIntensity = 0.6f;
      net.scenery.boxes.push_back(arm);
      heads.push_back({static_cast<int>(ji), ap.routeAxis, Pose2(pHead.x(), pHead.y(), ap.heading), 5.0});
    }
    for (const auto& hd : heads) {
      if (hd.junction != static_cast<int>(ji)) continue;
      Box housing;
      housing.pose = hd.pose, housing.length = 0.3, housing.width = 0.42, housing.height = 1.0;
      housing.z0 = hd.z0, housing.color = {28, 30, 32}, housing.kind = BoxKind::kOther;
      housing.lidarIntensity = 0.5f;
      net.scenery.boxes.push_back(housing);
    }
  }

  // Vehicles that start inside a junction (or past its stop line) hold it from the first step.
  for (auto& v : vehicles) {
    if (v.parked) continue;
    for (const auto& pass : v.passes) {
      const double g = (pass.stopU - v.u) * v.dir - v.length / 2;
      const double past = (v.u - pass.exitU) * v.dir - v.length / 2;
      if (g < -0.5 && past <= 0) holds[static_cast<size_t>(pass.junction)].push_back({&v, pass.routeAxis, v.dir});
    }
  }

  uint64_t tokenState = seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL;
  out.log.name = name;
  out.log.mapName = std::string("synthetic_") + scenarioName(scenario);
  out.log.scenario = scenarioName(scenario);
  out.log.map = net.map;

  for (int step = 0; step <= steps; ++step) {
    const double t = step * dt;
    const Pose2 ep = egoPose();
    // Obstacles as everyone sees them this step.
    std::vector<Obstacle> obstacles;
    Ego* egoSelf = &ego;
    auto straightAhead = [](const Pose2& p, const Vec2& vel) {
      std::array<Pose2, 3> out;
      for (int k = 1; k <= 3; ++k)
        out[static_cast<size_t>(k - 1)] = Pose2(p.x + k * vel.x(), p.y + k * vel.y(), p.heading);
      return out;
    };
    {
      // The ego on its own path (its lane offset along the route).
      std::array<Pose2, 3> pred;
      for (int k = 1; k <= 3; ++k) {
        const double uu = ego.u + ego.v * k;
        const Vec2 p = route.offsetPoint(uu, ego.offset(uu));
        pred[static_cast<size_t>(k - 1)] =
            EgoVehicle::center(Pose2(p.x(), p.y(), route.heading(uu)));
      }
      obstacles.push_back({EgoVehicle::center(ep), EgoVehicle::kLength, EgoVehicle::kWidth,
                           Vec2(std::cos(ep.heading), std::sin(ep.heading)) * ego.v, false, false,
                           egoSelf, pred});
    }
    for (const auto& v : vehicles)
      if (v.alive) {
        const Pose2 p = v.pose();
        std::array<Pose2, 3> pred;
        for (int k = 1; k <= 3; ++k) {
          // Along its reference at its speed, with the lateral move it is making (cut-ins).
          const double uu = v.u + v.dir * v.v * k;
          pred[static_cast<size_t>(k - 1)] = v.poseAt(uu, v.offsetAt(t + k));
        }
        obstacles.push_back({p, v.length, v.width,
                             Vec2(std::cos(p.heading), std::sin(p.heading)) * v.v, v.parked || v.blocked,
                             false, &v, pred});
      }
    for (const auto& p : peds)
      obstacles.push_back({Pose2(p.pos.x(), p.pos.y(), p.heading), 0.6, 0.6, p.vel, false, true, &p,
                           straightAhead(Pose2(p.pos.x(), p.pos.y(), p.heading), p.vel)});
    for (const auto& s : statics)
      obstacles.push_back({s.pose, s.length, s.width, Vec2(0, 0), true, false, &s,
                           straightAhead(s.pose, Vec2(0, 0))});

    // ---- record a frame ----
    if (step % keepEvery == 0) {
      data::Frame f;
      tokenState += 0x9E3779B97F4A7C15ULL;
      uint64_t z = tokenState;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      z ^= z >> 31;
      char tok[17];
      std::snprintf(tok, sizeof tok, "%016llx", static_cast<unsigned long long>(z));
      f.token = tok;
      f.timestampUs = static_cast<int64_t>(std::llround(step * dt * 1e6));
      f.ego.pose = ep;
      f.ego.vx = ego.v, f.ego.vy = 0, f.ego.ax = ego.a, f.ego.ay = ego.v * yawRate;
      // NAVSIM command rule on the lane the ego drives in (or changes to).
      const Vec2 ahead = route.offsetPoint(ego.u + 20.0, ego.d1);
      f.ego.command = commandFromLateral(ep.applyInverse(ahead).y());
      f.annotations.routeRoadblocks = net.routeRoadblocksFrom(ego.u);
      DynamicFrame dyn;
      // Signals: the route axis governs every connector of the junction roadblock (forward and
      // oncoming), as nuPlan's lane-connector traffic light data.
      for (const auto& j : net.junctions) {
        if (!j.signalized || (j.center - ep.position()).norm() > params.annotationRadius + j.halfSize) continue;
        const auto status = j.signal(true, t);
        for (int dir : {1, -1})
          for (int k = 0; k < net.lanes; ++k)
            f.annotations.trafficLights.push_back({laneIdOf(j.roadblock, dir, k), status});
      }
      for (const auto& hd : heads) {
        const auto status = net.junctions[static_cast<size_t>(hd.junction)].signal(hd.routeAxis, t);
        const Rgb lit[3] = {{255, 40, 30}, {255, 190, 20}, {40, 255, 90}};
        const data::TrafficLightStatus order[3] = {data::TrafficLightStatus::kRed, data::TrafficLightStatus::kYellow,
                                                   data::TrafficLightStatus::kGreen};
        for (int i = 0; i < 3; ++i) {
          Box lamp;
          // On the face toward the approaching traffic, red on top.
          lamp.pose = hd.pose.compose(Pose2(-0.17, 0, 0));
          lamp.length = 0.06, lamp.width = 0.3, lamp.height = 0.28;
          lamp.z0 = hd.z0 + 0.68 - 0.32 * i;
          const bool on = status == order[i];
          lamp.color = on ? lit[i] : Rgb{45, 45, 45};
          lamp.kind = on ? BoxKind::kLamp : BoxKind::kOther;
          lamp.lidarIntensity = 0.8f;
          dyn.boxes.push_back(lamp);
        }
      }
      for (const auto& o : obstacles) {
        if (o.self == egoSelf) continue;
        if ((o.pose.position() - ep.position()).norm() > params.annotationRadius) continue;
        data::AgentBox a;
        a.pose = o.pose, a.length = o.length, a.width = o.width, a.vx = o.vel.x(), a.vy = o.vel.y();
        if (o.pedestrian) {
          const auto* p = static_cast<const Pedestrian*>(o.self);
          a.track = p->track, a.type = AgentType::kPedestrian, a.height = 1.75;
          a.length = 0.6, a.width = 0.6;
        } else if (o.isStatic && !o.pedestrian) {
          bool isVeh = false;
          for (const auto& v : vehicles)
            if (&v == o.self) isVeh = true;
          if (isVeh) {
            const auto* v = static_cast<const Vehicle*>(o.self);
            a.track = v->track, a.type = AgentType::kVehicle, a.height = v->height;
          } else {
            const auto* s = static_cast<const StaticObject*>(o.self);
            a.track = s->track, a.type = s->type, a.height = s->height;
          }
        } else {
          const auto* v = static_cast<const Vehicle*>(o.self);
          a.track = v->track, a.type = AgentType::kVehicle, a.height = v->height;
        }
        f.annotations.agents.push_back(a);
      }
      for (const auto& v : vehicles) {
        if (!v.alive) continue;
        const Pose2 p = v.pose();
        if ((p.position() - ep.position()).norm() > 150) continue;
        Box body;
        body.pose = p, body.length = v.length, body.width = v.width, body.height = v.height * 0.6,
        body.z0 = 0.25;
        body.color = v.color, body.kind = BoxKind::kVehicle, body.lidarIntensity = 0.7f;
        Box cabin = body;
        cabin.length = v.length * 0.55, cabin.width = v.width * 0.92,
        cabin.z0 = 0.25 + v.height * 0.6;
        cabin.height = v.height * 0.4 - 0.25, cabin.color = {40, 50, 60},
        cabin.lidarIntensity = 0.2f;
        cabin.pose = p.compose(Pose2(-v.length * 0.08, 0, 0));
        Box under = body;
        under.z0 = 0.0, under.height = 0.25, under.length = v.length * 0.9,
        under.color = {20, 20, 20};
        dyn.boxes.push_back(body), dyn.boxes.push_back(cabin), dyn.boxes.push_back(under);
      }
      for (const auto& p : peds) {
        Box b;
        b.pose = Pose2(p.pos.x(), p.pos.y(), p.heading), b.length = 0.35, b.width = 0.5,
        b.height = 1.5;
        b.color = {static_cast<uint8_t>(60 + (p.track.size() * 37) % 150), 60, 120};
        b.kind = BoxKind::kPedestrian, b.lidarIntensity = 0.5f;
        dyn.boxes.push_back(b);
        dyn.spheres.push_back(
            {Eigen::Vector3d(p.pos.x(), p.pos.y(), 1.62), 0.13, {220, 180, 150}, 0.4f});
      }
      for (const auto& s : statics) {
        Box b;
        b.pose = s.pose, b.length = s.length, b.width = s.width, b.height = s.height;
        b.color = s.type == AgentType::kTrafficCone ? Rgb{255, 110, 0} : Rgb{220, 40, 40};
        b.kind = s.type == AgentType::kTrafficCone ? BoxKind::kCone : BoxKind::kBarrier;
        b.lidarIntensity = 0.9f;
        dyn.boxes.push_back(b);
      }
      out.log.frames.push_back(std::move(f));
      out.dynamics.push_back(std::move(dyn));
    }
    if (step == steps) break;

    // ---- expert ego ----
    const double horizon = std::max(60.0, ego.v * 6.0);
    auto egoOffset = [&](double uu) { return ego.offset(uu); };
    Leader lead = findLeader(route, 1, ego.u, egoOffset, EgoVehicle::kFrontLength,
                             EgoVehicle::kWidth / 2, horizon, obstacles, egoSelf);
    bool nearJunction = false;
    for (const auto& j : net.junctions)
      nearJunction = nearJunction || (ego.u > j.uEntry - 45 && ego.u < j.uExit + 5);
    // Trial lane change: the ego's corridor box by box along the manoeuvre against every object,
    // now and predicted.
    auto pathFree = [&](const Ego& trial, double len) {
      for (double du = 0; du <= len + 30; du += 1.0) {
        const double uu = ego.u + du, d = trial.offset(uu);
        const Vec2 p = route.offsetPoint(uu, d);
        const Pose2 c = EgoVehicle::center(Pose2(p.x(), p.y(), route.heading(uu)));
        const double tArrive = du / std::max(ego.v, 2.0);
        for (const auto& o : obstacles) {
          if (o.self == egoSelf) continue;
          const Vec2 op = o.pose.position() + std::min(tArrive, 4.0) * o.vel;
          if ((op - c.position()).norm() > 12) continue;
          const Pose2 opose(op.x(), op.y(), o.pose.heading);
          if (boxesOverlap(c, EgoVehicle::kLength + 3.0, EgoVehicle::kWidth + 0.6, opose, o.length, o.width))
            return false;
        }
      }
      return true;
    };
    auto changeLength = [&]() { return std::clamp(2.8 * ego.v, 12.0, 32.0); };
    const bool inLaneChange = ego.lcU1 > ego.u;
    // Back from the oncoming lane once the blockage is behind.
    if (ego.overtaking && !inLaneChange && ego.u - EgoVehicle::kRearLength > ego.passU + 4.0) {
      const double len = changeLength();
      Ego trial = ego;
      trial.d0 = ego.d1, trial.d1 = net.laneOffset(ego.lane, 1), trial.lcU0 = ego.u, trial.lcU1 = ego.u + len;
      if (pathFree(trial, len)) {
        ego = trial;
        ego.overtaking = false;
        ++out.laneChanges;
        lead = findLeader(route, 1, ego.u, egoOffset, EgoVehicle::kFrontLength, EgoVehicle::kWidth / 2, horizon,
                          obstacles, egoSelf);
      }
    }
    // Lane change around a static blockage when the neighbouring lane is free; on a one-lane road
    // an overtake through the oncoming lane when no oncoming car is near for the whole manoeuvre.
    if (!inLaneChange && !ego.overtaking && lead.obs && lead.obs->isStatic && lead.gap < 55 && !nearJunction) {
      const double len = changeLength();
      for (int side : {1, -1}) {
        const int k = ego.lane + side;
        const bool overtake = net.lanes == 1 && side == 1 && ego.lane == 0;
        if (!overtake && (k < 0 || k >= net.lanes)) continue;
        if (lead.gap < 0.45 * len) continue;
        Ego trial = ego;
        trial.d0 = ego.d1, trial.d1 = overtake ? net.laneOffset(0, -1) : net.laneOffset(k, 1), trial.lcU0 = ego.u,
        trial.lcU1 = ego.u + len;
        bool free = pathFree(trial, len);
        // Nobody close behind in the target lane.
        for (const auto& o : obstacles) {
          if (!free || o.self == egoSelf || o.isStatic) continue;
          const auto pr = route.project(o.pose.position(), ego.u - 30, ego.u);
          if (std::abs(pr.second - trial.d1) < w / 2 && pr.first > ego.u - 30 && pr.first <= ego.u) free = false;
        }
        double passU = 0;
        if (free && overtake) {
          // The blockage: static objects in the ego's lane from the lead on (a car and its cones).
          const auto prLead = route.project(lead.obs->pose.position());
          passU = prLead.first;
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
          // Oncoming cars must stay away until the ego is back in its lane (a short blockage only:
          // no overtaking a queue).
          const double dist = passU + 4.0 + len + EgoVehicle::kLength - ego.u;
          const double tm = ego.v > 3.0 ? dist / ego.v : std::sqrt(2.0 * dist / 1.2);
          if (passU - prLead.first > 25.0) free = false;
          for (const auto& v : vehicles) {
            if (!v.alive || v.ref != &route || v.dir > 0 || v.u < ego.u - 5) continue;
            if (v.u - v.v * (tm + 2.0) < ego.u + dist + 8.0) free = false;
          }
          if (nearAnyJunction(passU, 60, 5) || nearAnyJunction(ego.u, 45, 5)) free = false;
        }
        if (free) {
          ego = trial;
          if (overtake) {
            ego.overtaking = true;
            ego.passU = passU;
          } else {
            ego.lane = k;
          }
          ++out.laneChanges;
          lead = findLeader(route, 1, ego.u, egoOffset, EgoVehicle::kFrontLength, EgoVehicle::kWidth / 2, horizon,
                            obstacles, egoSelf);
          break;
        }
      }
    }
    // Junctions: stop at red (and at yellow when it can stop comfortably), wait while conflicting
    // traffic holds the junction or will reach it before the ego has crossed; else commit.
    const double egoFront = ego.u + EgoVehicle::kFrontLength;
    for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
      const auto& j = net.junctions[ji];
      if (egoCleared(static_cast<int>(ji))) {
        release(ji, egoSelf);
        continue;
      }
      const double g = (j.uEntry - 1.0) - egoFront;  // to the stop line
      if (g > std::max(60.0, ego.v * ego.v / 2.0 + 20.0)) continue;
      const bool held = holdsJunction(ji, egoSelf);
      const auto light = j.signal(true, t);
      const bool canStop = g > ego.v * ego.v / (2 * 3.0) + 0.5;
      bool wait = false;
      if (held) {
        // Committed; it gives the junction back only if the light changed while it can still stop.
        if (j.signalized && light != data::TrafficLightStatus::kGreen && canStop) {
          release(ji, egoSelf);
          wait = true;
        }
      } else if (g > -0.5) {
        if (j.signalized && light == data::TrafficLightStatus::kRed) wait = true;
        if (j.signalized && light == data::TrafficLightStatus::kYellow && canStop) wait = true;
        if (conflictingHold(ji, egoSelf, true, 1)) wait = true;
        if (!wait) {
          // Time to clear the junction box from here.
          const double dist = std::max(g, 0.0) + (j.uExit - j.uEntry) + EgoVehicle::kLength + 2.0;
          const double tClear = ego.v > 3.0 ? dist / ego.v : (-ego.v + std::sqrt(ego.v * ego.v + 2.4 * dist)) / 1.2;
          for (const auto& v : vehicles) {
            if (!v.alive || v.parked || v.holding) continue;
            for (const auto& pass : v.passes) {
              if (pass.junction != static_cast<int>(ji) || pass.done) continue;
              if (!conflicts(ji, true, 1, pass.routeAxis, v.dir)) continue;
              const double gv = (pass.stopU - v.u) * v.dir - v.length / 2;
              if (gv < -0.5) continue;  // inside: it holds the junction
              if (v.v < 1.0 && gv > 3.0) continue;
              if (gv / std::max(v.v, 1.0) < tClear + 1.5) wait = true;
            }
          }
        }
        if (!wait && g < ego.v * ego.v / (2 * 2.0) + 5.0) holds[ji].push_back({egoSelf, true, 1});
      }
      if (wait) {
        const double gap = std::max(g, 0.05);
        if (gap < lead.gap) lead = {gap, 0.0, nullptr};
      }
    }
    // Curvature-limited desired speed over the lookahead (|a_lat| <= 2 m/s^2, braking 1.5 m/s^2).
    double v0 = net.speedLimit;
    for (double ds = 0; ds < 80; ds += 2.0) {
      // Curvature of the ego's own offset path, kappa / (1 - kappa d) (inner lanes turn tighter).
      const double kr = route.curvature(ego.u + ds);
      const double k = std::abs(kr / std::max(0.2, 1 - kr * ego.offset(ego.u + ds)));
      const double vCurve = k > 1e-4 ? std::sqrt(2.0 / k) : 1e9;
      v0 = std::min(v0, std::sqrt(vCurve * vCurve + 2 * 1.5 * ds));
    }
    const bool staticLead = lead.obs && lead.obs->isStatic;
    double aCmd = idm(ego.v, v0, lead.gap, lead.vLead, staticLead ? egoIdmStatic : egoIdm);
    // Jerk limits keep the expert inside NAVSIM's comfort bounds (lon jerk < 4.13 m/s^3) unless
    // braking.
    const double jerkUp = 3.0 * dt, jerkDown = (aCmd < -2.5 ? 12.0 : 4.0) * dt;
    ego.a = std::clamp(aCmd, ego.a - jerkDown, ego.a + jerkUp);
    const double vNew = std::max(0.0, ego.v + ego.a * dt);
    if (vNew == 0.0 && ego.a < 0) ego.a = ego.v > 0 ? -ego.v / dt : 0.0;
    const double ds = 0.5 * (ego.v + vNew) * dt;
    ego.v = vNew;
    {
      const double d = ego.offset(ego.u), k = route.curvature(ego.u);
      const double dd = (ego.offset(ego.u + 0.25) - ego.offset(ego.u - 0.25)) / 0.5;
      ego.u += ds / std::max(0.2, std::hypot(1 - k * d, dd));
    }
    const double newHeading = egoPose().heading;
    yawRate = wrapAngle(newHeading - prevHeading) / dt;
    prevHeading = newHeading;

    // ---- other vehicles ----
    for (auto& v : vehicles) {
      if (!v.alive) continue;
      if (v.parked) {
        if (v.releaseT < 0 || t < v.releaseT) continue;
        v.parked = false;  // the queue moves off
      }
      // A cut-in starts only into a free gap (ahead of the ego by a margin, nobody else beside).
      if (v.lcT0 >= 0 && t >= v.lcT0 && t < v.lcT0 + dt) {
        bool free = (v.u - v.length / 2) - (ego.u + EgoVehicle::kFrontLength) > 9.0;
        for (const auto& o : vehicles)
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
      v.d = v.offsetAt(t);
      Leader l = findLeader(
          *v.ref, v.dir, v.u, [&](double) { return v.d; }, v.length / 2, v.width / 2,
          std::max(40.0, v.v * 5.0), obstacles, &v);
      v.blocked = l.obs && l.obs->isStatic && v.v < 0.2 && l.gap < 8.0;
      // Junction rules: signals, yielding to the ego, and never entering while a conflicting
      // road user holds the junction.
      v.holding = false;
      for (auto& pass : v.passes) {
        if (pass.done) continue;
        const size_t ji = static_cast<size_t>(pass.junction);
        const auto& j = net.junctions[ji];
        const double g = (pass.stopU - v.u) * v.dir - v.length / 2;
        const double past = (v.u - pass.exitU) * v.dir - v.length / 2;
        if (past > 0) {
          pass.done = true;
          release(ji, &v);
          continue;
        }
        const bool held = holdsJunction(ji, &v);
        if (g < -0.5) {
          // Inside or committed (also a car that starts in the junction): it holds it.
          if (!held) holds[ji].push_back({&v, pass.routeAxis, v.dir});
          break;
        }
        if (g > 60.0) break;
        const auto light = j.signal(pass.routeAxis, t);
        const bool canStop = g > v.v * v.v / (2 * 3.0) + 0.5;
        bool stop = false;
        if (held) {
          if (j.signalized && light != data::TrafficLightStatus::kGreen && canStop) {
            release(ji, &v);
            stop = true;
          }
        } else {
          if (j.signalized && (light == data::TrafficLightStatus::kRed ||
                               (light == data::TrafficLightStatus::kYellow && canStop)))
            stop = true;
          // Yielding to the ego: at unsignalised junctions, and where the route turns also the
          // oncoming traffic that shares the ego's green (it waits instead of sweeping the corner
          // with the ego).
          if ((!j.signalized || pass.routeAxis) && v.yields && conflicts(ji, pass.routeAxis, v.dir, true, 1) &&
              egoApproaching(ji))
            stop = true;
          if (conflictingHold(ji, &v, pass.routeAxis, v.dir)) stop = true;
          if (!stop && g < v.v * v.v / (2 * 2.5) + 4.0) holds[ji].push_back({&v, pass.routeAxis, v.dir});
        }
        if (stop) {
          v.holding = true;
          if (g < l.gap) l = {std::max(g, 0.05), 0.0, nullptr};
        }
        break;  // only the next junction on its path matters
      }
      double vd = v.vDesired;
      for (double ds2 = 0; ds2 < 50; ds2 += 2.5) {
        const double k = std::abs(v.ref->curvature(v.u + v.dir * ds2));
        if (k > 1e-4) vd = std::min(vd, std::sqrt(2.5 / k + 2 * 2.0 * ds2));
      }
      v.a = idm(v.v, vd, l.gap, l.vLead, carIdm);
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
        for (size_t ji = 0; ji < holds.size(); ++ji) release(ji, &v);
      }
    }
    // ---- pedestrians ----
    for (auto& p : peds) {
      if (p.phase == 0 && p.triggerU >= 0) {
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
  return out;
}

}  // namespace td::engine::world
