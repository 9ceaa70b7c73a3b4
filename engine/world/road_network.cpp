// Route road generation (pieces chosen per scenario), junction cross roads, lane graph, drivable
// polygons, markings, curbs and off-road scenery.
#include "engine/world/road_network.hpp"

#include <algorithm>
#include <cmath>

namespace td::engine::world {
namespace {

constexpr double kStep = 0.5;  // reference sampling (m)
constexpr double kSidewalk = 3.0;

struct Builder {
  std::vector<Vec2> pts{Vec2(0, 0)};
  double heading = 0;
  double length = 0;
  void forward(double ds) {
    pts.push_back(pts.back() + ds * Vec2(std::cos(heading), std::sin(heading)));
    length += ds;
  }
  void straight(double len) {
    const int n = std::max(1, static_cast<int>(std::round(len / kStep)));
    for (int i = 0; i < n; ++i) forward(len / n);
  }
  // A turn by `angle` whose curvature ramps linearly from 0 to 1/radius over `spiral` metres,
  // holds, and ramps back (clothoid - arc - clothoid). Roads are laid out with such transition
  // curves so the wheel never has to jump: a curvature step is a steering step no driver (and no
  // LQR tracker with actuator lag, as NAVSIM's) can follow. The spirals turn spiral / radius in
  // total, so spiral <= radius * |angle|; spiral = 0 is a plain arc.
  void arc(double radius, double angle, double spiral = 0.0) {
    const double arcLen = radius * std::abs(angle);
    spiral = std::clamp(spiral, 0.0, arcLen);
    const double len = arcLen + spiral;  // two spirals of `spiral` m replace `spiral` m of arc
    const int n = std::max(1, static_cast<int>(std::round(len / kStep)));
    const double ds = len / n;
    auto kappaAt = [&](double s) {  // |curvature| * radius, in [0, 1]
      if (spiral <= 0.0) return 1.0;
      return std::clamp(std::min(s, len - s) / spiral, 0.0, 1.0);
    };
    double total = 0.0;
    for (int i = 0; i < n; ++i) total += kappaAt((i + 0.5) * ds);
    // Sampled at step midpoints; rescaled so the turn is exactly `angle`.
    const double scale = angle / total;
    for (int i = 0; i < n; ++i) {
      const double dh = scale * kappaAt((i + 0.5) * ds);
      heading += 0.5 * dh;  // midpoint rule keeps the chord on the arc
      forward(ds);
      heading += 0.5 * dh;
    }
  }
};

// Spiral length of a road curve: half of the turn in transitions, at most 40 m per spiral
// (transition lengths of urban road design, a few seconds of steering at the curve speed).
double roadSpiral(double radius, double angle) {
  return std::min(0.5 * radius * std::abs(angle), 40.0);
}

// A junction turn of 90 degrees with spirals taking kTurnSpiralShare of it, scaled to start on the
// entry edge and end on the exit edge of a junction of half size `halfSize` (the tangents meet at
// the junction centre). The shape is self-similar in the radius, so one finely sampled run gives
// the tangent length per metre of radius. Returns the middle radius.
constexpr double kTurnSpiralShare = 0.7;
constexpr double kMinTurnRadius = 10.0;
double junctionTurnRadius(double halfSize) {
  constexpr double kProbeRadius = 100.0;  // finely sampled at kStep: tangent length per radius
  Builder probe;
  probe.arc(kProbeRadius, kPi / 2, kTurnSpiralShare * kProbeRadius * kPi / 2);
  return halfSize * kProbeRadius / probe.pts.back().x();
}

Rgb pick(Rng& rng, const std::vector<Rgb>& palette) {
  return palette[static_cast<size_t>(rng.uniformInt(0, static_cast<int64_t>(palette.size()) - 1))];
}

std::vector<Vec2> bandPolygon(const Polyline& ref, double u0, double u1, double dRight,
                              double dLeft) {
  auto right = ref.sampleOffset(u0, u1, dRight, 1.0);
  auto left = ref.sampleOffset(u0, u1, dLeft, 1.0);
  std::vector<Vec2> poly = right;
  poly.insert(poly.end(), left.rbegin(), left.rend());
  return poly;
}

}  // namespace

const char* scenarioName(Scenario s) {
  static const char* const kNames[] = {
      "follow",     "stopped_vehicle",   "curve",      "s_bend",         "turn_left",
      "turn_right", "junction_straight", "pedestrian", "parked_blockage", "traffic_light",
      "red_light_start", "lead_brake", "cut_in", "unprotected_cross", "overtake"};
  return kNames[static_cast<int>(s)];
}

data::TrafficLightStatus Junction::signal(bool routeAxis, double t) const {
  using S = data::TrafficLightStatus;
  if (!signalized) return S::kUnknown;
  const double c = cycle();
  double tau = std::fmod(t + signalOffset, c);
  if (tau < 0) tau += c;
  const double crossStart = greenRoute + kYellow + kAllRed;
  if (routeAxis) {
    if (tau < greenRoute) return S::kGreen;
    return tau < greenRoute + kYellow ? S::kYellow : S::kRed;
  }
  if (tau < crossStart || tau >= crossStart + greenCross + kYellow) return S::kRed;
  return tau < crossStart + greenCross ? S::kGreen : S::kYellow;
}

bool RoadNetwork::drivable(const Vec2& p) const {
  for (const auto& d : map.drivable)
    if (pointInPolygon(p, d.polygon)) return true;
  return false;
}

const RouteSpan& RoadNetwork::spanAt(double u) const {
  for (const auto& s : spans)
    if (u < s.u1) return s;
  return spans.back();
}

std::vector<int> RoadNetwork::routeRoadblocksFrom(double u) const {
  std::vector<int> out;
  for (const auto& s : spans)
    if (s.u1 > u) out.push_back(s.roadblock);
  return out;
}

RoadNetwork generateRoadNetwork(const RoadParams& params, Rng& rng) {
  RoadNetwork net;
  const double pLanes = rng.uniform();
  net.lanes = pLanes < 0.4 ? 1 : (pLanes < 0.8 ? 2 : 3);
  if (params.scenario == Scenario::kCutIn) net.lanes = std::max(net.lanes, 2);
  if (params.scenario == Scenario::kOvertake) net.lanes = 1;
  net.laneWidth = rng.uniform(3.3, 3.7);
  net.speedLimit = rng.uniform(11.0, 14.0);
  const double hw = net.halfWidth(), kb = net.kerbOffset();

  // ---- route reference -------------------------------------------------------------------------
  Builder b;
  struct PieceMark {
    double u0, u1;
    int junction;
  };
  std::vector<PieceMark> marks;
  auto mark = [&](double u0, int junction) { marks.push_back({u0, b.length, junction}); };
  auto straight = [&](double len) {
    const double u0 = b.length;
    b.straight(len);
    mark(u0, -1);
  };
  auto arc = [&](double radius, double angle) {
    const double u0 = b.length;
    b.arc(radius, angle, roadSpiral(radius, angle));
    mark(u0, -1);
  };
  auto junction = [&](int turn, bool tee) {
    Junction j;
    j.halfSize = hw + 6.0;
    if (turn != 0) {
      // Corner radii suited to the turn: the innermost lane of a right turn (the outermost forward
      // lane, offset (lanes - 0.5) w inside the route reference) keeps a middle radius of at least
      // kMinTurnRadius, so the expert turns at a walking-pace-plus speed without cutting the kerb.
      const double innerOffset = (net.lanes - 0.5) * net.laneWidth;
      const double perRadius = j.halfSize / junctionTurnRadius(j.halfSize);  // tangent per radius
      j.halfSize = std::max(j.halfSize, perRadius * (kMinTurnRadius + innerOffset));
    }
    j.heading = b.heading;
    j.turn = turn;
    j.center = b.pts.back() + j.halfSize * Vec2(std::cos(b.heading), std::sin(b.heading));
    if (tee) {
      // A T-junction lacks one arm the route does not use.
      if (turn == 0)
        j.arms[rng.bernoulli(0.5) ? 0 : 2] = false;
      else if (rng.bernoulli(0.5))
        j.arms[1] = false;
      else
        j.arms[turn > 0 ? 2 : 0] = false;
    }
    j.uEntry = b.length;
    if (turn == 0) {
      b.straight(2 * j.halfSize);
    } else {
      const double r = junctionTurnRadius(j.halfSize);
      b.arc(r, turn * kPi / 2, kTurnSpiralShare * r * kPi / 2);
    }
    j.uExit = b.length;
    const Vec2 e(std::cos(j.heading - kPi / 2),
                 std::sin(j.heading - kPi / 2));  // toward the right arm
    const double L = j.crossArmLength + j.halfSize;
    j.cross = Polyline({j.center - L * e, j.center, j.center + L * e});
    j.crossArmOpen[0] = j.arms[0] && turn != 1;
    j.crossArmOpen[1] = j.arms[2] && turn != -1;
    net.junctions.push_back(j);
    mark(j.uEntry, static_cast<int>(net.junctions.size()) - 1);
  };
  auto signalize = [&](Junction& j) {
    j.signalized = true;
    j.greenRoute = rng.uniform(8, 14);
    j.greenCross = rng.uniform(7, 11);
    j.signalOffset = rng.uniform(0, j.cycle());
  };
  const double sign = rng.bernoulli(0.5) ? 1.0 : -1.0;
  // A straight-through junction further along (a second event in the log), signalised or not.
  auto laterJunction = [&](double p) {
    if (!rng.bernoulli(p)) return;
    junction(0, rng.bernoulli(0.3));
    if (rng.bernoulli(0.6)) signalize(net.junctions.back());
  };
  switch (params.scenario) {
    case Scenario::kCurve:
      straight(rng.uniform(40, 70));
      arc(rng.uniform(25, 70), sign * rng.uniform(0.9, 1.9));
      break;
    case Scenario::kSBend: {
      straight(rng.uniform(35, 60));
      const double r = rng.uniform(30, 60), a = rng.uniform(0.6, 1.1);
      arc(r, sign * a);
      arc(r, -sign * a);
      break;
    }
    case Scenario::kTurnLeft:
    case Scenario::kTurnRight:
    case Scenario::kJunctionStraight: {
      const int turn = params.scenario == Scenario::kTurnLeft    ? 1
                       : params.scenario == Scenario::kTurnRight ? -1
                                                                 : 0;
      straight(rng.uniform(80, 120));
      junction(turn, rng.bernoulli(0.4));
      if (rng.bernoulli(0.4)) signalize(net.junctions.back());
      straight(100);
      break;
    }
    case Scenario::kTrafficLight:
    case Scenario::kUnprotectedCross: {
      const double r = rng.uniform();
      const int turn = r < 0.25 ? 1 : (r < 0.5 ? -1 : 0);
      straight(rng.uniform(45, 95));
      junction(turn, rng.bernoulli(0.3));
      if (params.scenario == Scenario::kTrafficLight) signalize(net.junctions.back());
      straight(rng.uniform(60, 100));
      laterJunction(0.3);
      break;
    }
    case Scenario::kRedLightStart: {
      // The stop line 1 m before the junction: the ego (rear axle at u = 15) waits right at it
      // or queued behind one or two cars.
      straight(15.0 + 4.05 + 1.5 + (rng.bernoulli(0.5) ? 0.0 : rng.uniform(12, 24)));
      junction(rng.bernoulli(0.7) ? 0 : (rng.bernoulli(0.5) ? 1 : -1), rng.bernoulli(0.3));
      signalize(net.junctions.back());
      straight(rng.uniform(80, 120));
      laterJunction(0.4);
      break;
    }
    case Scenario::kOvertake:
      straight(rng.uniform(160, 220));
      break;
    default:
      straight(rng.uniform(120, 170));
      laterJunction(0.45);
      straight(rng.uniform(20, 60));
      if (rng.bernoulli(0.5)) arc(rng.uniform(150, 400), sign * rng.uniform(0.2, 0.5));
      break;
  }
  while (b.length < params.minLength) {
    const double r = rng.uniform();
    if (r < 0.5)
      straight(rng.uniform(60, 150));
    else
      arc(rng.uniform(60, 300), (rng.bernoulli(0.5) ? 1 : -1) * rng.uniform(0.3, 1.0));
  }
  straight(60);  // lookahead margin past the end of the drive
  net.route = Polyline(b.pts);
  int nextRoadblock = 1;
  for (const auto& m : marks) net.spans.push_back({m.u0, m.u1, nextRoadblock++, m.junction});
  for (auto& s : net.spans)
    if (s.junction >= 0) net.junctions[static_cast<size_t>(s.junction)].roadblock = s.roadblock;

  // ---- annotations: lanes, drivable polygons, curbs
  // ----------------------------------------------
  const double w = net.laneWidth;
  auto laneId = [](int roadblock, int dir, int k) { return laneIdOf(roadblock, dir, k); };
  for (size_t si = 0; si < net.spans.size(); ++si) {
    const auto& s = net.spans[si];
    for (int dir : {1, -1})
      for (int k = 0; k < net.lanes; ++k) {
        data::Lane lane;
        lane.id = laneId(s.roadblock, dir, k);
        lane.roadblock = s.roadblock;
        lane.connector = s.junction >= 0;
        lane.width = w;
        lane.speedLimit = net.speedLimit;
        const double d = net.laneOffset(k, dir);
        lane.centerline = net.route.sampleOffset(s.u0, s.u1, d, 1.0);
        lane.polygon = bandPolygon(net.route, s.u0, s.u1, d - w / 2, d + w / 2);
        if (dir < 0) {
          std::reverse(lane.centerline.begin(), lane.centerline.end());
        }
        if (dir > 0 && si + 1 < net.spans.size())
          lane.successors.push_back(laneId(net.spans[si + 1].roadblock, 1, k));
        if (dir < 0 && si > 0)
          lane.successors.push_back(laneId(net.spans[si - 1].roadblock, -1, k));
        net.map.lanes.push_back(std::move(lane));
      }
    data::DrivablePolygon dp;
    dp.roadblock = s.roadblock;
    if (s.junction >= 0) {
      const auto& j = net.junctions[static_cast<size_t>(s.junction)];
      dp.intersection = true;
      const Pose2 c(j.center.x(), j.center.y(), j.heading);
      const double h = j.halfSize + 0.5;
      dp.polygon = {c.apply({-h, -h}), c.apply({h, -h}), c.apply({h, h}), c.apply({-h, h})};
    } else {
      // 0.5 m overlap with the neighbours so no boundary seam is "off road".
      dp.polygon = bandPolygon(net.route, s.u0 - 0.5, s.u1 + 0.5, -kb, kb);
      net.map.curbs.push_back(net.route.sampleOffset(s.u0, s.u1, -kb, 2.0));
      net.map.curbs.push_back(net.route.sampleOffset(s.u0, s.u1, kb, 2.0));
    }
    net.map.drivable.push_back(std::move(dp));
  }
  for (auto& j : net.junctions) {
    const double L = j.crossArmLength, h = j.halfSize;
    for (int arm = 0; arm < 2; ++arm) {
      if (!j.crossArmOpen[arm]) continue;
      const double u0 = arm == 0 ? 0.0 : L + 2 * h - 0.5, u1 = arm == 0 ? L + 0.5 : 2 * L + 2 * h;
      data::DrivablePolygon dp;
      dp.roadblock = nextRoadblock++;
      dp.polygon = bandPolygon(j.cross, u0, u1, -kb, kb);
      for (int dir : {1, -1})
        for (int k = 0; k < net.lanes; ++k) {
          data::Lane lane;
          lane.id = laneId(dp.roadblock, dir, k);
          lane.roadblock = dp.roadblock;
          lane.width = w;
          lane.speedLimit = net.speedLimit;
          lane.centerline = j.cross.sampleOffset(u0, u1, net.laneOffset(k, dir), 1.0);
          if (dir < 0) std::reverse(lane.centerline.begin(), lane.centerline.end());
          lane.polygon = bandPolygon(j.cross, u0, u1, net.laneOffset(k, dir) - w / 2,
                                     net.laneOffset(k, dir) + w / 2);
          net.map.lanes.push_back(std::move(lane));
        }
      net.map.curbs.push_back(j.cross.sampleOffset(u0, u1, -kb, 2.0));
      net.map.curbs.push_back(j.cross.sampleOffset(u0, u1, kb, 2.0));
      net.map.drivable.push_back(std::move(dp));
    }
  }

  // ---- scenery: ground, markings, curbs
  // ------------------------------------------------------------
  WorldSnapshot& sc = net.scenery;
  const Rgb asphalt{58, 60, 64}, sidewalk{150, 148, 140}, curb{185, 185, 180};
  auto addRoadSurface = [&](const Polyline& ref, double u0, double u1, bool markings) {
    sc.ground.push_back({bandPolygon(ref, u0, u1, -kb, kb), asphalt, 2});
    sc.ground.push_back({bandPolygon(ref, u0, u1, -kb - kSidewalk, -kb), sidewalk, 1});
    sc.ground.push_back({bandPolygon(ref, u0, u1, kb, kb + kSidewalk), sidewalk, 1});
    for (double side : {-1.0, 1.0})
      for (double u = u0; u < u1 - 0.1; u += 3.0) {
        const double um = std::min(u + 1.5, u1);
        Box box;
        const Vec2 p = ref.offsetPoint(um, side * (kb + 0.125));
        box.pose = Pose2(p.x(), p.y(), ref.heading(um));
        box.length = std::min(3.0, u1 - u), box.width = 0.25, box.height = 0.15;
        box.color = curb, box.kind = BoxKind::kCurb, box.lidarIntensity = 0.4f;
        sc.boxes.push_back(box);
      }
    if (!markings) return;
    sc.lines.push_back({ref.sampleOffset(u0, u1, 0.12, 1.0), 0.12, {230, 190, 50}, 0, 0, 10});
    sc.lines.push_back({ref.sampleOffset(u0, u1, -0.12, 1.0), 0.12, {230, 190, 50}, 0, 0, 10});
    for (double side : {-1.0, 1.0}) {
      sc.lines.push_back(
          {ref.sampleOffset(u0, u1, side * (hw - 0.3), 1.0), 0.15, {235, 235, 235}, 0, 0, 10});
      for (int k = 1; k < net.lanes; ++k)
        sc.lines.push_back(
            {ref.sampleOffset(u0, u1, side * k * w, 1.0), 0.15, {235, 235, 235}, 3.0, 6.0, 10});
    }
  };
  for (const auto& s : net.spans) {
    if (s.junction >= 0) {
      const auto& j = net.junctions[static_cast<size_t>(s.junction)];
      const Pose2 c(j.center.x(), j.center.y(), j.heading);
      const double h = j.halfSize;
      sc.ground.push_back({{c.apply({-h, -h}), c.apply({h, -h}), c.apply({h, h}), c.apply({-h, h})},
                           {62, 63, 67},
                           2});
      // Corner sidewalk squares where no arm runs.
      for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
          const Vec2 a = c.apply({sx * (kb + kSidewalk), sy * (kb + kSidewalk)}),
                     o = c.apply({sx * kb, sy * kb});
          const Vec2 p1 = c.apply({sx * kb, sy * (kb + kSidewalk)}),
                     p2 = c.apply({sx * (kb + kSidewalk), sy * kb});
          std::vector<Vec2> poly = {o, p1, a, p2};
          if (sx * sy < 0) std::reverse(poly.begin(), poly.end());
          sc.ground.push_back({poly, sidewalk, 3});
        }
      // Stop line across the incoming forward lanes.
      sc.lines.push_back({{net.route.offsetPoint(j.uEntry - 1.0, -0.2),
                           net.route.offsetPoint(j.uEntry - 1.0, -hw + 0.3)},
                          0.4,
                          {240, 240, 240},
                          0,
                          0,
                          11});
    } else {
      addRoadSurface(net.route, s.u0, s.u1, true);
    }
  }
  for (const auto& j : net.junctions)
    for (int arm = 0; arm < 2; ++arm)
      if (j.crossArmOpen[arm]) {
        const double L = j.crossArmLength, h = j.halfSize;
        addRoadSurface(j.cross, arm == 0 ? 0.0 : L + 2 * h, arm == 0 ? L : 2 * L + 2 * h, true);
      }

  // ---- off-road scenery: buildings, trees, poles
  // ----------------------------------------------------
  auto clearOfRoads = [&](const Vec2& p, double margin) {
    const auto pr = net.route.project(p);
    if (std::abs(pr.second) < kb + margin) return false;
    for (const auto& j : net.junctions) {
      const auto pc = j.cross.project(p);
      const double L = j.crossArmLength, h = j.halfSize;
      const bool inLeft = pc.first <= L + h && j.arms[0], inRight = pc.first >= L + h && j.arms[2];
      if ((inLeft || inRight) && std::abs(pc.second) < kb + margin) return false;
      if ((p - j.center).norm() < h + margin) return false;
    }
    return !net.drivable(p);
  };
  const std::vector<Rgb> buildingColors = {{170, 120, 90},  {200, 190, 170}, {120, 130, 150},
                                           {180, 170, 140}, {150, 90, 80},   {210, 210, 200},
                                           {100, 110, 120}};
  for (int side : {-1, 1}) {
    double u = rng.uniform(0, 8);
    while (u < net.route.length()) {
      const double r = rng.uniform();
      const double hd = net.route.heading(u);
      if (r < 0.45) {
        const double len = rng.uniform(8, 22), depth = rng.uniform(8, 16);
        const double lat = side * (kb + kSidewalk + rng.uniform(1.5, 6.0) + depth / 2);
        const Vec2 p = net.route.offsetPoint(u + len / 2, lat);
        Box box;
        box.pose = Pose2(p.x(), p.y(), hd);
        box.length = len, box.width = depth, box.height = rng.uniform(5, 22);
        box.color = pick(rng, buildingColors), box.kind = BoxKind::kBuilding,
        box.lidarIntensity = 0.25f;
        bool ok = true;
        for (const auto& c : boxCorners(box.pose, len + 2, depth + 2))
          ok = ok && clearOfRoads(c, kSidewalk + 1.0);
        if (ok) sc.boxes.push_back(box);
        u += len + rng.uniform(2, 8);
      } else if (r < 0.8) {
        const Vec2 p = net.route.offsetPoint(u, side * (kb + kSidewalk + rng.uniform(1.5, 4.0)));
        if (clearOfRoads(p, kSidewalk + 1.0)) {
          const double h = rng.uniform(2.0, 3.5), cr = rng.uniform(1.5, 2.8);
          sc.cylinders.push_back({p, 0.25, h + 0.5, 0.0, {95, 70, 45}, 0.3f});
          sc.spheres.push_back({Eigen::Vector3d(p.x(), p.y(), h + cr * 0.8),
                                cr,
                                {static_cast<uint8_t>(rng.uniformInt(40, 80)),
                                 static_cast<uint8_t>(rng.uniformInt(100, 140)), 50},
                                0.15f});
        }
        u += rng.uniform(5, 12);
      } else {
        const Vec2 p = net.route.offsetPoint(u, side * (kb + 0.7));
        if (clearOfRoads(p, 0.5))
          sc.cylinders.push_back({p, 0.12, rng.uniform(6, 8), 0.0, {110, 110, 115}, 0.6f});
        u += rng.uniform(10, 25);
      }
    }
  }
  return net;
}

}  // namespace td::engine::world
