// Procedural road network of one log: a route road (straights, curves, S-bends, 3/4-way junctions),
// cross roads at junctions, the lane graph / drivable area annotations and the static scenery.
#pragma once
#include <string>
#include <vector>

#include "engine/core/rng.hpp"
#include "engine/data/scene.hpp"
#include "engine/world/geometry.hpp"
#include "engine/world/snapshot.hpp"

namespace td::engine::world {

// What a log is built around; the mix makes plans that ignore the sensors fail.
enum class Scenario {
  kFollow,
  kStoppedVehicle,
  kCurve,
  kSBend,
  kTurnLeft,
  kTurnRight,
  kJunctionStraight,
  kPedestrian,
  kParkedBlockage,
  // World v2: events where the ego status alone cannot tell what comes next.
  kTrafficLight,       // a signalised junction reached at any phase (stop at red, go at green)
  kRedLightStart,      // the ego waits at a red light (first or queued) and restarts at green
  kLeadBrake,          // the lead vehicle brakes hard without warning, stops, drives on
  kCutIn,              // a car from the next lane cuts in ahead of the ego
  kUnprotectedCross,   // unsignalised junction whose cross traffic does not yield: wait for a gap
  kOvertake            // a broken-down car on a one-lane road: pass it through the oncoming lane
};
constexpr int kNumScenarios = 15;
const char* scenarioName(Scenario s);

// A junction on the route. `heading` is the route's incoming heading; arms are
// 0 = left (heading + 90 deg), 1 = straight, 2 = right (relative to the incoming road).
struct Junction {
  Vec2 center{0, 0};
  double heading = 0, halfSize = 10;
  int turn = 0;  // +1 left, 0 straight, -1 right
  bool arms[3] = {true, true, true};
  double uEntry = 0, uExit = 0;  // route reference arc length at the junction edges
  int roadblock = 0;
  // The cross road: a straight reference from the left arm's far end through the centre to the
  // right arm's far end; vehicles on it wait at the stop line until the ego has cleared the
  // junction.
  Polyline cross;
  double crossArmLength = 80;
  bool crossArmOpen[2] = {false, false};  // left arm / right arm exists and is not the route's exit
  // Traffic signal (world v2). Two phases: the route axis (route and oncoming traffic) and the
  // cross axis, each green -> yellow (kYellow s) -> all red (kAllRed s); the cycle starts at
  // t = -signalOffset with the route axis green.
  bool signalized = false;
  double greenRoute = 10, greenCross = 8, signalOffset = 0;
  static constexpr double kYellow = 3.0, kAllRed = 2.0;
  double cycle() const { return greenRoute + greenCross + 2 * (kYellow + kAllRed); }
  // The light shown to the route axis (routeAxis) or the cross axis at time t.
  data::TrafficLightStatus signal(bool routeAxis, double t) const;
};

struct RouteSpan {
  double u0 = 0, u1 = 0;
  int roadblock = 0;
  int junction = -1;  // index into junctions, or -1 for a road piece
};

struct RoadNetwork {
  Polyline route;  // the route road's reference (centre line between the two directions)
  int lanes = 1;   // per direction
  double laneWidth = 3.5;
  double speedLimit = 13.0;
  std::vector<RouteSpan> spans;
  std::vector<Junction> junctions;
  data::MapAnnotations map;
  WorldSnapshot scenery;  // static geometry (ground, markings, curbs, buildings, trees, poles)

  // Paved shoulder between the outer lane edge and the kerb. A real roadblock is the whole paved
  // surface (nuPlan drivable area), not just the lanes: the shoulder gives a car in the outer lane
  // the half-metre-plus of slack a kerbside lane has, which a tracked trajectory uses in turns.
  double shoulder = kShoulder;
  static constexpr double kShoulder = 1.0;

  double halfWidth() const { return lanes * laneWidth; }        // lanes only
  double kerbOffset() const { return halfWidth() + shoulder; }  // paved surface (drivable area)
  // Lateral offset of lane k (0 = innermost) for the forward (dir = +1) or oncoming (dir = -1)
  // side.
  double laneOffset(int k, int dir) const { return -dir * (k + 0.5) * laneWidth; }
  bool drivable(const Vec2& p) const;
  const RouteSpan& spanAt(double u) const;
  // Route roadblocks from the one containing u onwards (NAVSIM roadblock_ids).
  std::vector<int> routeRoadblocksFrom(double u) const;
  // Lane ids of the forward lane k in the roadblock at u (for the route annotation).
};

struct RoadParams {
  Scenario scenario = Scenario::kFollow;
  double minLength = 450;  // route reference length to generate at least
};

// Lane ids of the lane graph: roadblock * 100 + k (forward lane k) or + 50 + k (oncoming lane k).
inline int laneIdOf(int roadblock, int dir, int k) { return roadblock * 100 + (dir > 0 ? k : 50 + k); }

// Deterministic for a given Rng state.
RoadNetwork generateRoadNetwork(const RoadParams& params, Rng& rng);

}  // namespace td::engine::world
