// Names of commands / agent types / cameras, and NAVSIM's sliding-window scene cutting.
#include "engine/data/scene.hpp"

#include "engine/core/error.hpp"

namespace td::engine::data {

const std::array<const char*, kNumCameras> kCameraNames = {"CAM_L0", "CAM_F0", "CAM_R0"};

namespace {
const char* const kCommandNames[] = {"left", "forward", "right", "unknown"};
const char* const kAgentTypeNames[] = {"vehicle",  "pedestrian", "bicycle",       "traffic_cone",
                                       "barrier",  "czone_sign", "generic_object"};
const char* const kTrafficLightNames[] = {"green", "yellow", "red", "unknown"};
}  // namespace

const char* trafficLightStatusName(TrafficLightStatus s) { return kTrafficLightNames[static_cast<int>(s)]; }
TrafficLightStatus trafficLightStatusFromName(const std::string& s) {
  for (int i = 0; i < 4; ++i)
    if (s == kTrafficLightNames[i]) return static_cast<TrafficLightStatus>(i);
  throw Error("unknown traffic light status '" + s + "' (expected green, yellow, red or unknown)");
}

const char* commandName(DrivingCommand c) { return kCommandNames[static_cast<int>(c)]; }
DrivingCommand commandFromName(const std::string& s) {
  for (int i = 0; i < 4; ++i)
    if (s == kCommandNames[i]) return static_cast<DrivingCommand>(i);
  throw Error("unknown driving command '" + s + "' (expected left, forward, right or unknown)");
}

const char* agentTypeName(AgentType t) { return kAgentTypeNames[static_cast<int>(t)]; }
AgentType agentTypeFromName(const std::string& s) {
  for (int i = 0; i < 7; ++i)
    if (s == kAgentTypeNames[i]) return static_cast<AgentType>(i);
  throw Error("unknown agent type '" + s + "'");
}

std::vector<int> sliceScenes(const Log& log) {
  std::vector<int> out;
  const int n = static_cast<int>(log.frames.size());
  for (int first = 0; first + kSceneFrames <= n; ++first) {
    // NAVSIM drops windows whose current frame has no route (SceneFilter has_route).
    if (log.frames[static_cast<size_t>(first + kCurrentFrame)].annotations.routeRoadblocks.empty()) continue;
    out.push_back(first);
  }
  return out;
}

}  // namespace td::engine::data
