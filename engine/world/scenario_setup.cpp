// The world of a simulated log at t = 0: the ego, the scenario's key actors, background traffic,
// strolling pedestrians and the traffic light heads. Every random draw of a log after its road
// network happens here, in a fixed order (same seed, same world).
#include <algorithm>
#include <cstdio>
#include <iterator>

#include "engine/world/sim_state.hpp"

namespace td::engine::world::sim {
namespace {

using data::AgentType;
constexpr double kEgoU0 = SimState::kEgoU0;

std::string trackId(SimState& s, const char* kind) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_%s_%03d", s.name.c_str(), kind, s.nextTrack++);
  return std::string(buf);
}

constexpr Rgb kCarColors[] = {{200, 30, 30}, {30, 60, 160},   {230, 230, 230},
                              {30, 30, 30},  {130, 130, 135}, {200, 170, 40},
                              {40, 120, 60}, {170, 90, 30},   {90, 150, 200}};

// A car (sometimes a truck) in lane `lane` of `ref`, driving in direction `dir`; not placed yet.
Vehicle newCar(SimState& s, const Polyline* ref, int dir, int lane, double u, double v) {
  Rng& rng = s.rng;
  Vehicle c;
  c.track = trackId(s, "veh");
  c.ref = ref, c.dir = dir, c.d = -dir * (lane + 0.5) * s.net.laneWidth, c.u = u;
  const bool truck = rng.bernoulli(0.12);
  c.length = truck ? rng.uniform(7, 10) : rng.uniform(4.2, 5.0);
  c.width = truck ? 2.5 : rng.uniform(1.8, 2.0);
  c.height = truck ? rng.uniform(3.0, 3.6) : rng.uniform(1.45, 1.8);
  c.color = kCarColors[static_cast<size_t>(
      rng.uniformInt(0, static_cast<int64_t>(std::size(kCarColors)) - 1))];
  c.vDesired = rng.uniform(0.7, 1.05) * s.net.speedLimit;
  c.v = v;
  return c;
}

// Whether p is at least `margin` from every vehicle placed so far (keeps spawns apart).
bool farFromOthers(const SimState& s, const Pose2& p, double margin) {
  for (const auto& v : s.vehicles)
    if ((v.pose().position() - p.position()).norm() < margin) return false;
  return true;
}

// A crossing pedestrian at route arc length crossU with one of the three behaviours, a zebra
// crossing under it.
void crossingPedestrian(SimState& s, double crossU, int mode) {
  Rng& rng = s.rng;
  const Polyline& route = s.route;
  const double kb = s.net.kerbOffset();
  Pedestrian p;
  p.track = trackId(s, "ped");
  p.crossU = crossU;
  p.mode = mode;
  const double side = rng.bernoulli(0.5) ? -1.0 : 1.0;
  p.pos = route.offsetPoint(p.crossU, side * (kb + (mode == 0 ? 1.2 : 0.4)));
  p.target = route.offsetPoint(p.crossU, -side * (kb + 1.2));
  p.afterTarget = route.offsetPoint(p.crossU + 30, -side * (kb + 1.5));
  p.speed = rng.uniform(1.1, 1.6) * (mode == 2 ? 1.25 : 1.0);
  p.triggerU = p.crossU - rng.uniform(28, 42);
  p.heading = route.heading(p.crossU) - side * kPi / 2;
  s.peds.push_back(p);
  for (double lat = -kb + 0.5; lat < kb - 0.4; lat += 1.0) {
    const Pose2 c(route.offsetPoint(p.crossU, lat).x(), route.offsetPoint(p.crossU, lat).y(),
                  route.heading(p.crossU));
    s.net.scenery.ground.push_back({{c.apply({-1.5, -0.25}), c.apply({1.5, -0.25}),
                                     c.apply({1.5, 0.25}), c.apply({-1.5, 0.25})},
                                    {235, 235, 235},
                                    4});
  }
}

int pedestrianMode(Rng& rng) {
  const double r = rng.uniform();
  return r < 0.4 ? 0 : (r < 0.7 ? 1 : 2);
}

// A lead that brakes hard without warning at a random moment, waits, and drives on.
void suddenBrake(Rng& rng, Vehicle& c) {
  c.brakeT = rng.uniform(2.0, 11.0);
  c.brakeDecel = rng.uniform(3.0, 5.0);
  c.brakeHold = rng.uniform(1.5, 5.0);
}

void placeLead(SimState& s) {
  Rng& rng = s.rng;
  auto lead = newCar(s, &s.route, 1, s.ego.lane, kEgoU0 + rng.uniform(18, 30), s.ego.v);
  lead.vDesired = s.scenario == Scenario::kFollow ? rng.uniform(4.0, 7.5) : rng.uniform(8.0, 12.0);
  if (s.scenario == Scenario::kLeadBrake || rng.bernoulli(0.4)) suddenBrake(rng, lead);
  s.vehicles.push_back(lead);
}

// The cutter drives next to the ego, a little ahead, and moves into the ego's lane.
void placeCutIn(SimState& s) {
  Rng& rng = s.rng;
  const Ego& ego = s.ego;
  const int lanes = s.net.lanes;
  const int side = ego.lane == 0 ? 1 : (ego.lane == lanes - 1 ? -1 : (rng.bernoulli(0.5) ? 1 : -1));
  // Its speed is drawn before its place (the order the data sets use).
  const double vRatio = rng.uniform(0.95, 1.1);
  const double ahead = rng.uniform(14, 24);
  auto c = newCar(s, &s.route, 1, ego.lane + side, kEgoU0 + ahead, ego.v * vRatio);
  c.vDesired = std::max(c.v, rng.uniform(7.0, 10.0));
  c.lcT0 = rng.uniform(1.5, 8.0);
  c.lcT1 = c.lcT0 + rng.uniform(2.5, 3.5);
  c.lcD0 = c.d, c.lcD1 = s.net.laneOffset(ego.lane, 1);
  if (rng.bernoulli(0.3)) {
    suddenBrake(rng, c);
    c.brakeT = c.lcT1 + rng.uniform(1.0, 4.0);
  }
  s.vehicles.push_back(c);
}

// The light is red from the start and turns green 2-9 s in; queued cars (if the stop line is
// further ahead) wait in front of the ego.
void placeRedLightQueue(SimState& s) {
  Rng& rng = s.rng;
  auto& j = s.net.junctions.front();
  const double tGreen = rng.uniform(2.0, 9.0);
  j.greenCross = std::max(j.greenCross, tGreen);
  j.signalOffset = j.cycle() - tGreen;
  s.ego.v = 0.0;
  double u = j.uEntry - 1.0 - 0.3;  // front of the first queued car at the stop line
  while (u - 4.6 - 6.0 > kEgoU0 + EgoVehicle::kFrontLength) {
    auto c = newCar(s, &s.route, 1, s.ego.lane, 0.0, 0.0);
    c.u = u - c.length / 2;
    if (c.u - c.length / 2 - 2.0 < kEgoU0 + EgoVehicle::kFrontLength) break;
    s.vehicles.push_back(c);
    u = c.u - c.length / 2 - rng.uniform(2.0, 3.0);
  }
}

// A traffic cone at route arc length u, lateral offset d.
StaticObject coneAt(SimState& s, double u, double d) {
  StaticObject cone;
  cone.track = trackId(s, "cone");
  const Vec2 q = s.route.offsetPoint(u, d);
  cone.pose = Pose2(q.x(), q.y(), s.route.heading(u));
  return cone;
}

// A broken-down car (or two) in the only forward lane, warning cones behind it.
void placeBrokenDown(SimState& s) {
  Rng& rng = s.rng;
  auto car = newCar(s, &s.route, 1, 0, kEgoU0 + rng.uniform(50, 80), 0.0);
  car.parked = true;
  car.d += rng.uniform(-0.2, 0.3);
  s.vehicles.push_back(car);
  if (rng.bernoulli(0.3)) {
    auto second =
        newCar(s, &s.route, 1, 0, car.u + car.length / 2 + rng.uniform(2.0, 4.0) + 2.3, 0.0);
    second.parked = true;
    s.vehicles.push_back(second);
  }
  s.statics.push_back(coneAt(s, car.u - car.length / 2 - 3.0, car.d));
}

void placeStoppedVehicle(SimState& s) {
  Rng& rng = s.rng;
  const int lanes = s.net.lanes;
  const int lane = lanes == 1 ? 0 : static_cast<int>(rng.uniformInt(0, lanes - 1));
  if (rng.bernoulli(0.7)) s.ego.lane = lane;
  auto car = newCar(s, &s.route, 1, lane, kEgoU0 + rng.uniform(45, 75), 0.0);
  car.parked = true;
  // Sometimes it is a car waiting in the lane that moves off (the ego stopped behind it restarts).
  const bool movesOff = rng.bernoulli(0.4);
  if (movesOff) car.releaseT = rng.uniform(6.0, 13.0);
  s.vehicles.push_back(car);
  for (int i = 1; i <= (movesOff ? 0 : 2); ++i)
    s.statics.push_back(
        coneAt(s, car.u - car.length / 2 - 4.0 * i, car.d + rng.uniform(-0.3, 0.3)));
}

void placeParkedBlockage(SimState& s) {
  Rng& rng = s.rng;
  const int lanes = s.net.lanes;
  const double kb = s.net.kerbOffset(), hw = s.net.halfWidth();
  s.ego.lane = lanes - 1;
  double u = kEgoU0 + rng.uniform(45, 70);
  const int n = static_cast<int>(rng.uniformInt(1, 3));
  for (int i = 0; i < n; ++i) {
    auto car = newCar(s, &s.route, 1, lanes - 1, u, 0.0);
    car.parked = true;
    car.d = -(kb - car.width / 2 - 0.15);  // against the kerb, sticking ~1 m into the lane
    s.vehicles.push_back(car);
    u += car.length + rng.uniform(1.0, 3.0);
  }
  // A barrier at the curb would block the whole lane on narrow roads: cones instead. The barrier's
  // track number is still taken (the cones' ids count it).
  (void)trackId(s, "barrier");
  for (int i = 0; i < 3; ++i)
    s.statics.push_back(coneAt(s, kEgoU0 + 40 + 3.0 * i, -(hw - 0.4 - 0.3 * i)));
}

}  // namespace

void placeEgoAndKeyActors(SimState& s) {
  Rng& rng = s.rng;
  const Scenario scenario = s.scenario;
  s.ego.lane = static_cast<int>(rng.uniformInt(0, s.net.lanes - 1));
  s.ego.v = rng.uniform(6.0, 10.0);
  s.ego.u = kEgoU0;

  switch (scenario) {
    case Scenario::kFollow:
    case Scenario::kLeadBrake:
      placeLead(s);
      break;
    case Scenario::kCutIn:
      placeCutIn(s);
      break;
    case Scenario::kRedLightStart:
      placeRedLightQueue(s);
      break;
    case Scenario::kOvertake:
      placeBrokenDown(s);
      break;
    case Scenario::kStoppedVehicle:
      placeStoppedVehicle(s);
      break;
    case Scenario::kParkedBlockage:
      placeParkedBlockage(s);
      break;
    case Scenario::kPedestrian: {
      const int mode = pedestrianMode(rng);  // drawn before the place (the order the data sets use)
      crossingPedestrian(s, kEgoU0 + rng.uniform(50, 75), mode);
      break;
    }
    default:  // no key actor: the road (curves, junctions, lights) or its cross traffic
      break;
  }
  // A second event further along: another crossing pedestrian.
  if (scenario != Scenario::kPedestrian && scenario != Scenario::kRedLightStart &&
      rng.bernoulli(0.35)) {
    const double u = kEgoU0 + rng.uniform(95, 150);
    if (!nearAnyJunction(s.net, u, 40, 30) && u < s.route.length() - 80)
      crossingPedestrian(s, u, pedestrianMode(rng));
  }
}

void placeBackgroundTraffic(SimState& s) {
  Rng& rng = s.rng;
  RoadNetwork& net = s.net;
  const Polyline& route = s.route;
  const double kb = net.kerbOffset();
  // Forward traffic starts beyond a scenario's standing obstacles: a background car stuck behind
  // a blockage (it never changes lanes) would wall the ego in behind it.
  double clearFrom = kEgoU0;
  for (const auto& v : s.vehicles)
    if (v.parked && v.ref == &route) clearFrom = std::max(clearFrom, v.u + 15.0);
  for (const auto& st : s.statics)
    clearFrom = std::max(clearFrom, route.project(st.pose.position()).first + 15.0);
  for (int k = 0; k < net.lanes; ++k) {
    double u = std::max(kEgoU0 + rng.uniform(25, 60), clearFrom);
    while (u < route.length() - 40) {
      if (rng.bernoulli(0.5)) {
        auto c = newCar(s, &route, 1, k, u, rng.uniform(6, 10));
        if (farFromOthers(s, c.pose(), 14)) s.vehicles.push_back(c);
      }
      u += rng.uniform(35, 90);
    }
    if (rng.bernoulli(0.35)) {
      auto c = newCar(s, &route, 1, k, kEgoU0 - rng.uniform(18, 30), s.ego.v);
      if (farFromOthers(s, c.pose(), 14)) s.vehicles.push_back(c);
    }
    u = rng.uniform(10, 50);
    while (u < route.length() - 10) {
      if (rng.bernoulli(0.6)) {
        auto c = newCar(s, &route, -1, k, u, rng.uniform(7, 11));
        if (farFromOthers(s, c.pose(), 14)) s.vehicles.push_back(c);
      }
      // Light oncoming traffic where the ego has to pass through the oncoming lane.
      u += s.scenario == Scenario::kOvertake ? rng.uniform(90, 220) : rng.uniform(30, 80);
    }
  }
  // Stationary vehicles parked at the curb further along (visual structure, sometimes intruding
  // into the outer lane). Not on one-lane roads: there nobody but the ego could pass them.
  for (double u = kEgoU0 + rng.uniform(90, 150); net.lanes > 1 && u < route.length() - 60;
       u += rng.uniform(60, 160)) {
    if (net.spanAt(u).junction >= 0 || nearAnyJunction(net, u, 25, 25)) continue;
    auto car = newCar(s, &route, 1, net.lanes - 1, u, 0.0);
    car.parked = true;
    car.d = -(kb - car.width / 2 - 0.15);
    if (farFromOthers(s, car.pose(), 12)) s.vehicles.push_back(car);
  }
  // Cross traffic: cars waiting at the stop lines and, upstream, cars driving towards the
  // junction. At signalised junctions they follow their lights; at the others most yield to the
  // ego, some do not (in unprotected_cross none of the moving ones do).
  for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
    const auto& j = net.junctions[ji];
    const double L = j.crossArmLength, h = j.halfSize;
    const bool unprotected = s.scenario == Scenario::kUnprotectedCross && ji == 0;
    for (int arm = 0; arm < 2; ++arm) {
      if (!j.crossArmOpen[arm]) continue;
      const int dir = arm == 0 ? 1 : -1;  // inbound direction on the cross reference
      const double stopU = arm == 0 ? L - 1.0 : L + 2 * h + 1.0;
      for (int k = 0; k < net.lanes; ++k) {
        double u = stopU - dir * rng.uniform(2.6, 4.0);
        if (!unprotected && rng.bernoulli(0.6)) {
          for (int q = 0; q < 2 && (dir > 0 ? u > 5 : u < 2 * L + 2 * h - 5); ++q) {
            auto c = newCar(s, &j.cross, dir, k, u, 0.0);
            c.u = u - dir * c.length / 2;
            c.yields = !rng.bernoulli(0.25);
            s.vehicles.push_back(c);
            u -= dir * (c.length + rng.uniform(5, 12));
          }
        }
        // Moving cross traffic further up the arm.
        const int moving =
            unprotected ? static_cast<int>(rng.uniformInt(1, 3)) : (rng.bernoulli(0.5) ? 1 : 0);
        // Unprotected: timed to reach the junction around when the ego does.
        const double vc = rng.uniform(7, 11);
        const double tArrive =
            (j.uEntry - kEgoU0 - EgoVehicle::kFrontLength) / std::max(s.ego.v, 4.0);
        double um = stopU - dir * (unprotected ? std::clamp(vc * tArrive + rng.uniform(-20.0, 15.0),
                                                            8.0, L - 10.0)
                                               : rng.uniform(30.0, 70.0));
        for (int q = 0; q < moving; ++q) {
          if (dir > 0 ? um < 5 : um > 2 * L + 2 * h - 5) break;
          auto c = newCar(s, &j.cross, dir, k, um, vc);
          c.yields = unprotected ? false : !rng.bernoulli(0.3);
          if (farFromOthers(s, c.pose(), 12)) s.vehicles.push_back(c);
          um -= dir * rng.uniform(25, 60);
        }
      }
    }
  }
  // Pedestrians strolling on the sidewalks (never entering the road).
  for (int i = 0; i < 4; ++i) {
    Pedestrian p;
    p.track = trackId(s, "ped");
    const double u = rng.uniform(20, route.length() - 40), side = rng.bernoulli(0.5) ? -1.0 : 1.0;
    const double lat = side * (kb + rng.uniform(0.8, 2.2));
    if (nearAnyJunction(net, u, 40, 40)) continue;
    p.pos = route.offsetPoint(u, lat);
    p.target = route.offsetPoint(u + (rng.bernoulli(0.5) ? 30 : -30), lat);
    p.afterTarget = p.target;
    p.speed = rng.uniform(0.8, 1.5);
    p.phase = 1;
    s.peds.push_back(p);
  }
}

void placeSignalHeads(SimState& s) {
  RoadNetwork& net = s.net;
  const Polyline& route = s.route;
  const double hw = net.halfWidth(), kb = net.kerbOffset();
  auto& heads = s.heads;
  for (size_t ji = 0; ji < net.junctions.size(); ++ji) {
    const auto& j = net.junctions[ji];
    if (!j.signalized) continue;
    const double h = j.halfSize;
    const Vec2 e(std::cos(j.heading - kPi / 2),
                 std::sin(j.heading - kPi / 2));  // toward the right arm
    struct Approach {
      Vec2 entry;
      double heading;
      bool routeAxis;
    };
    std::vector<Approach> approaches = {
        {route.point(j.uEntry), route.heading(j.uEntry), true},
        {route.point(j.uExit), wrapAngle(route.heading(j.uExit) + kPi), true}};
    if (j.crossArmOpen[0])
      approaches.push_back({j.center - h * e, std::atan2(e.y(), e.x()), false});
    if (j.crossArmOpen[1])
      approaches.push_back({j.center + h * e, std::atan2(-e.y(), -e.x()), false});
    for (const auto& ap : approaches) {
      const Vec2 fwd(std::cos(ap.heading), std::sin(ap.heading)), right(fwd.y(), -fwd.x());
      // Near side: on the kerb at the stop line, head at 2.4-3.4 m.
      const Vec2 pNear = ap.entry - 1.0 * fwd + right * (kb + 0.8);
      net.scenery.cylinders.push_back({pNear, 0.11, 3.5, 0.0, {70, 72, 76}, 0.6f});
      heads.push_back(
          {static_cast<int>(ji), ap.routeAxis, Pose2(pNear.x(), pNear.y(), ap.heading), 2.4});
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
      heads.push_back(
          {static_cast<int>(ji), ap.routeAxis, Pose2(pHead.x(), pHead.y(), ap.heading), 5.0});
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
}

}  // namespace td::engine::world::sim
