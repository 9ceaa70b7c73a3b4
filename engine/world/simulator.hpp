// The log simulator: IDM traffic, parked/broken vehicles, cones, pedestrians and the expert ego on a
// generated road network, stepped at 10 Hz and recorded at 2 Hz into a data::Log (sensors added later).
#pragma once
#include <string>
#include <vector>

#include "engine/data/scene.hpp"
#include "engine/world/road_network.hpp"
#include "engine/world/snapshot.hpp"

namespace td::engine::world {

struct WorldParams {
  double duration = 20.0;  // seconds of driving per log (frames at 0, 0.5, ..., duration)
  double simRate = 10.0;   // Hz
  double frameRate = 2.0;  // Hz, NAVSIM keeps 2 Hz
  double annotationRadius = 100.0;
};

// Dynamic geometry of one frame (what moves or was placed for the scenario); the static scenery
// lives in RoadNetwork::scenery.
struct DynamicFrame {
  std::vector<Box> boxes;
  std::vector<Sphere> spheres;
};

struct SimulatedLog {
  data::Log log;  // map, scenario, frames (ego, command, annotations); sensor file names empty
  RoadNetwork net;
  std::vector<DynamicFrame> dynamics;  // one per frame
  int laneChanges = 0;
  WorldSnapshot snapshot(size_t frame) const;  // scenery + that frame's dynamics
};

// The NAVSIM command rule (navsim driving_command): the route centreline point 20 m ahead, in the ego
// frame: lateral >= 2 m -> left, <= -2 m -> right, else forward.
data::DrivingCommand commandFromLateral(double lateralAt20m);

// Deterministic: same (params, scenario, seed, name) -> same log.
SimulatedLog simulateLog(const WorldParams& params, Scenario scenario, uint64_t seed, const std::string& name);

// A scenario drawn from the mix (weights documented in docs/data-format.md).
Scenario drawScenario(Rng& rng);

}  // namespace td::engine::world
