// Internal to engine/world (never included outside it): the log simulator's road users and the
// state of one simulated log, shared by its set-up (scenario_setup.cpp), the traffic model
// (traffic_model.cpp), the expert ego (expert.cpp) and the loop that records it (simulator.cpp).
// Every road user that moves does so along a reference polyline (route road or a junction's cross
// road) at a lateral offset; leaders are found by projecting every other object (now and predicted)
// onto that reference.
#pragma once
#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "engine/core/rng.hpp"
#include "engine/world/simulator.hpp"

namespace td::engine::world::sim {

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
  bool parked = false;   // parked or broken down: does not move (until releaseT, if set)
  double releaseT = -1;  // a queued car that moves off at this time (< 0: stays parked)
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
  data::AgentType type = data::AgentType::kTrafficCone;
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
  // The rear-axle pose on the route, heading along its own offset path.
  Pose2 pose(const Polyline& route) const {
    const double d = offset(u);
    const Vec2 p = route.offsetPoint(u, d);
    const double dd = (offset(u + 0.25) - offset(u - 0.25)) / 0.5;
    const double k = route.curvature(u);
    return Pose2(p.x(), p.y(), wrapAngle(route.heading(u) + std::atan2(dd, 1 - k * d)));
  }
  // Its rear has left the junction.
  bool cleared(const Junction& j) const { return u - EgoVehicle::kRearLength > j.uExit + 1.0; }
};

struct IdmParams {
  double aMax, b, T, s0, aMin;
};

struct Leader {
  double gap = 1e9, vLead = 0;
  const Obstacle* obs = nullptr;
};

// A traffic light head: one near-side pole per approach and one mast over the far side of the
// junction.
struct SignalHead {
  int junction;
  bool routeAxis;
  Pose2 pose;  // head centre on the ground plane, heading = the approach direction
  double z0;   // bottom of the head
};

// One log being simulated. Vehicles are placed during set-up only: `&vehicles[i]` (like `&ego`,
// `&peds[i]`, `&statics[i]`) is the road user's identity in obstacles and junction holds.
struct SimState {
  SimState(Scenario scenario, const std::string& name, Rng& rng, RoadNetwork& net)
      : scenario(scenario),
        name(name),
        rng(rng),
        net(net),
        route(net.route),
        holds(net.junctions.size()) {}

  static constexpr double kEgoU0 = 15.0;  // the ego's route arc length at t = 0

  const Scenario scenario;
  const std::string& name;
  Rng& rng;
  RoadNetwork& net;
  const Polyline& route;

  Ego ego;
  std::vector<Vehicle> vehicles;
  std::vector<Pedestrian> peds;
  std::vector<StaticObject> statics;
  int nextTrack = 0;                             // track ids are numbered in placement order
  std::vector<std::vector<JunctionHold>> holds;  // per junction
  std::vector<SignalHead> heads;
  double egoYawRate = 0, egoPrevHeading = 0;
  int laneChanges = 0;
};

// ---- scenario_setup.cpp: what the world holds at t = 0 (all random draws after the road network)
void placeEgoAndKeyActors(SimState& s);
void placeBackgroundTraffic(SimState& s);
void placeSignalHeads(SimState& s);  // poles, masts and housings into the scenery; s.heads

// ---- traffic_model.cpp: the other road users and the junction rules everyone keeps
double idm(double v, double v0, double gap, double vLead, const IdmParams& p);
// The closest obstacle whose (current or predicted) footprint enters the follower's corridor.
// offsetAt(u) gives the follower's lateral offset on `ref`; front/halfWidth its own extents.
Leader findLeader(const Polyline& ref, int dir, double u,
                  const std::function<double(double)>& offsetAt, double front, double halfWidth,
                  double horizon, const std::vector<Obstacle>& obstacles, const void* self);
bool nearAnyJunction(const RoadNetwork& net, double u, double before, double after);
// Whether movements (axis, dir) A and B conflict inside junction ji.
bool conflicts(const RoadNetwork& net, size_t ji, bool axisA, int dirA, bool axisB, int dirB);
bool conflictingHold(const SimState& s, size_t ji, const void* who, bool axis, int dir);
bool holdsJunction(const SimState& s, size_t ji, const void* who);
void releaseJunction(SimState& s, size_t ji, const void* who);
void assignJunctionPasses(SimState& s);
void takeStartingHolds(SimState& s);
// Everyone as everyone sees them at time t (the ego first, at pose egoPose).
std::vector<Obstacle> observeObstacles(const SimState& s, double t, const Pose2& egoPose);
void stepVehicles(SimState& s, const std::vector<Obstacle>& obstacles, double t, double dt);
void stepPedestrians(SimState& s, double dt);

// ---- expert.cpp: the expert ego's plan for one step, and its motion
void stepExpert(SimState& s, const std::vector<Obstacle>& obstacles, double t, double dt);

}  // namespace td::engine::world::sim
