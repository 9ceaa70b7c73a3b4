// The log simulator's loop: the world at t = 0 (scenario_setup.cpp), then 10 Hz steps of the
// expert ego (expert.cpp) and the other road users (traffic_model.cpp), recorded at 2 Hz into
// frames (ego state, command, annotations) and the dynamic geometry the sensors see.
#include "engine/world/simulator.hpp"

#include <cmath>
#include <cstdio>

#include "engine/core/rng.hpp"
#include "engine/world/sim_state.hpp"

namespace td::engine::world {
namespace {

using data::AgentType;
using sim::Obstacle;
using sim::SimState;

// The frame tokens: a splitmix64 stream seeded from the log seed.
std::string nextToken(uint64_t& state) {
  state += 0x9E3779B97F4A7C15ULL;
  uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  char tok[17];
  std::snprintf(tok, sizeof tok, "%016llx", static_cast<unsigned long long>(z));
  return tok;
}

// What a frame records: the ego state, its command, the route, the signals and every road user
// within the annotation radius.
data::Frame recordFrame(const SimState& s, const WorldParams& params,
                        const std::vector<Obstacle>& obstacles, const Pose2& ep, int step,
                        double dt, uint64_t& tokenState) {
  const sim::Ego& ego = s.ego;
  const RoadNetwork& net = s.net;
  const double t = step * dt;
  data::Frame f;
  f.token = nextToken(tokenState);
  f.timestampUs = static_cast<int64_t>(std::llround(step * dt * 1e6));
  f.ego.pose = ep;
  f.ego.vx = ego.v, f.ego.vy = 0, f.ego.ax = ego.a, f.ego.ay = ego.v * s.egoYawRate;
  // NAVSIM command rule on the lane the ego drives in (or changes to).
  const Vec2 ahead = s.route.offsetPoint(ego.u + 20.0, ego.d1);
  f.ego.command = commandFromLateral(ep.applyInverse(ahead).y());
  f.annotations.routeRoadblocks = net.routeRoadblocksFrom(ego.u);
  // Signals: the route axis governs every connector of the junction roadblock (forward and
  // oncoming), as nuPlan's lane-connector traffic light data.
  for (const auto& j : net.junctions) {
    if (!j.signalized || (j.center - ep.position()).norm() > params.annotationRadius + j.halfSize)
      continue;
    const auto status = j.signal(true, t);
    for (int dir : {1, -1})
      for (int k = 0; k < net.lanes; ++k)
        f.annotations.trafficLights.push_back({laneIdOf(j.roadblock, dir, k), status});
  }
  for (const auto& o : obstacles) {
    if (o.self == &ego) continue;
    if ((o.pose.position() - ep.position()).norm() > params.annotationRadius) continue;
    data::AgentBox a;
    a.pose = o.pose, a.length = o.length, a.width = o.width, a.vx = o.vel.x(), a.vy = o.vel.y();
    if (o.pedestrian) {
      const auto* p = static_cast<const sim::Pedestrian*>(o.self);
      a.track = p->track, a.type = AgentType::kPedestrian, a.height = 1.75;
      a.length = 0.6, a.width = 0.6;
    } else if (o.isStatic && !o.pedestrian) {
      bool isVeh = false;
      for (const auto& v : s.vehicles)
        if (&v == o.self) isVeh = true;
      if (isVeh) {
        const auto* v = static_cast<const sim::Vehicle*>(o.self);
        a.track = v->track, a.type = AgentType::kVehicle, a.height = v->height;
      } else {
        const auto* st = static_cast<const sim::StaticObject*>(o.self);
        a.track = st->track, a.type = st->type, a.height = st->height;
      }
    } else {
      const auto* v = static_cast<const sim::Vehicle*>(o.self);
      a.track = v->track, a.type = AgentType::kVehicle, a.height = v->height;
    }
    f.annotations.agents.push_back(a);
  }
  return f;
}

// What moves in a frame, as the sensors see it: lit signal lamps, vehicles, pedestrians, cones
// and barriers.
DynamicFrame recordDynamics(const SimState& s, const Pose2& ep, double t) {
  DynamicFrame dyn;
  for (const auto& hd : s.heads) {
    const auto status = s.net.junctions[static_cast<size_t>(hd.junction)].signal(hd.routeAxis, t);
    const Rgb lit[3] = {{255, 40, 30}, {255, 190, 20}, {40, 255, 90}};
    const data::TrafficLightStatus order[3] = {data::TrafficLightStatus::kRed,
                                               data::TrafficLightStatus::kYellow,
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
  for (const auto& v : s.vehicles) {
    if (!v.alive) continue;
    const Pose2 p = v.pose();
    if ((p.position() - ep.position()).norm() > 150) continue;
    Box body;
    body.pose = p, body.length = v.length, body.width = v.width, body.height = v.height * 0.6,
    body.z0 = 0.25;
    body.color = v.color, body.kind = BoxKind::kVehicle, body.lidarIntensity = 0.7f;
    Box cabin = body;
    cabin.length = v.length * 0.55, cabin.width = v.width * 0.92, cabin.z0 = 0.25 + v.height * 0.6;
    cabin.height = v.height * 0.4 - 0.25, cabin.color = {40, 50, 60}, cabin.lidarIntensity = 0.2f;
    cabin.pose = p.compose(Pose2(-v.length * 0.08, 0, 0));
    Box under = body;
    under.z0 = 0.0, under.height = 0.25, under.length = v.length * 0.9, under.color = {20, 20, 20};
    dyn.boxes.push_back(body), dyn.boxes.push_back(cabin), dyn.boxes.push_back(under);
  }
  for (const auto& p : s.peds) {
    Box b;
    b.pose = Pose2(p.pos.x(), p.pos.y(), p.heading), b.length = 0.35, b.width = 0.5, b.height = 1.5;
    b.color = {static_cast<uint8_t>(60 + (p.track.size() * 37) % 150), 60, 120};
    b.kind = BoxKind::kPedestrian, b.lidarIntensity = 0.5f;
    dyn.boxes.push_back(b);
    dyn.spheres.push_back(
        {Eigen::Vector3d(p.pos.x(), p.pos.y(), 1.62), 0.13, {220, 180, 150}, 0.4f});
  }
  for (const auto& st : s.statics) {
    Box b;
    b.pose = st.pose, b.length = st.length, b.width = st.width, b.height = st.height;
    b.color = st.type == AgentType::kTrafficCone ? Rgb{255, 110, 0} : Rgb{220, 40, 40};
    b.kind = st.type == AgentType::kTrafficCone ? BoxKind::kCone : BoxKind::kBarrier;
    b.lidarIntensity = 0.9f;
    dyn.boxes.push_back(b);
  }
  return dyn;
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

  SimState s(scenario, name, rng, out.net);
  sim::placeEgoAndKeyActors(s);
  sim::placeBackgroundTraffic(s);

  const double dt = 1.0 / params.simRate;
  const int steps = static_cast<int>(std::round(params.duration * params.simRate));
  const int keepEvery = static_cast<int>(std::round(params.simRate / params.frameRate));
  s.ego.d0 = s.ego.d1 = out.net.laneOffset(s.ego.lane, 1);
  s.egoPrevHeading = s.route.heading(s.ego.u);
  sim::assignJunctionPasses(s);
  sim::placeSignalHeads(s);
  sim::takeStartingHolds(s);

  uint64_t tokenState = seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL;
  out.log.name = name;
  out.log.mapName = std::string("synthetic_") + scenarioName(scenario);
  out.log.scenario = scenarioName(scenario);
  out.log.map = out.net.map;

  // Each step: everyone observes everyone, the frame is recorded (every keepEvery-th step), then
  // the ego plans and moves, then the other vehicles (in order) and the pedestrians.
  for (int step = 0; step <= steps; ++step) {
    const double t = step * dt;
    const Pose2 ep = s.ego.pose(s.route);
    const std::vector<Obstacle> obstacles = sim::observeObstacles(s, t, ep);
    if (step % keepEvery == 0) {
      out.log.frames.push_back(recordFrame(s, params, obstacles, ep, step, dt, tokenState));
      out.dynamics.push_back(recordDynamics(s, ep, t));
    }
    if (step == steps) break;
    sim::stepExpert(s, obstacles, t, dt);
    sim::stepVehicles(s, obstacles, t, dt);
    sim::stepPedestrians(s, dt);
  }
  out.laneChanges = s.laneChanges;
  return out;
}

}  // namespace td::engine::world
