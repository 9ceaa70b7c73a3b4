// The scene data model: logs of 2 Hz frames (ego state, sensor files, annotations) and NAVSIM-style scenes.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/core/se2.hpp"

namespace td::engine::data {

// NAVSIM `driving_command` one-hot order: (left, forward, right, unknown).
enum class DrivingCommand { kLeft = 0, kForward = 1, kRight = 2, kUnknown = 3 };
const char* commandName(DrivingCommand c);
DrivingCommand commandFromName(const std::string& s);  // throws Error on an unknown name

// OpenScene `gt_names`. Only vehicle / pedestrian / bicycle are "agents" (NAVSIM AGENT_TYPES).
enum class AgentType { kVehicle, kPedestrian, kBicycle, kTrafficCone, kBarrier, kCzoneSign, kGenericObject };
const char* agentTypeName(AgentType t);
AgentType agentTypeFromName(const std::string& s);  // throws Error on an unknown name
inline bool isAgentType(AgentType t) {
  return t == AgentType::kVehicle || t == AgentType::kPedestrian || t == AgentType::kBicycle;
}

// NAVSIM scene shape (navsim/common/dataclasses.py SceneFilter): 4 history frames incl. the current one,
// 10 future frames, 0.5 s apart; the current frame is index 3; the target is frames 4..11.
constexpr int kHistoryFrames = 4;
constexpr int kFutureFrames = 10;
constexpr int kSceneFrames = kHistoryFrames + kFutureFrames;
constexpr int kCurrentFrame = kHistoryFrames - 1;
constexpr int kTargetPoses = 8;
constexpr double kFrameInterval = 0.5;  // seconds between kept frames (2 Hz)

// Ego state of one frame: the rear axle in the global frame, dynamics in the ego frame
// (OpenScene ego_dynamic_state = [vx, vy, ax, ay]).
struct EgoState {
  Pose2 pose;
  double vx = 0, vy = 0, ax = 0, ay = 0;
  DrivingCommand command = DrivingCommand::kUnknown;
};

// One annotated object in one frame. Pose is the box centre in the GLOBAL frame (NAVSIM stores
// ego-frame boxes; the importer converts), velocity in the global frame (m/s).
struct AgentBox {
  std::string track;  // stable id over the log (OpenScene track_token)
  AgentType type = AgentType::kVehicle;
  Pose2 pose;
  double length = 4.5, width = 1.9, height = 1.6;
  double vx = 0, vy = 0;
};

// A lane or lane connector of the lane graph (nuPlan LANE / LANE_CONNECTOR).
struct Lane {
  int id = 0;
  int roadblock = 0;  // the roadblock (road piece or intersection) it belongs to
  bool connector = false;
  double width = 3.5;
  // nuPlan lane speed_limit_mps; <= 0 = unknown (PDM-Closed then uses its 15 m/s fallback).
  double speedLimit = 0.0;
  std::vector<Eigen::Vector2d> centerline;  // in driving direction, global frame
  std::vector<Eigen::Vector2d> polygon;     // lane area, counter-clockwise
  std::vector<int> successors;
};

// A drivable polygon: a road piece (ROADBLOCK) or a junction (INTERSECTION).
struct DrivablePolygon {
  int roadblock = 0;
  bool intersection = false;
  std::vector<Eigen::Vector2d> polygon;  // counter-clockwise, global frame
};

// The static map of one log (evaluation / display only).
struct MapAnnotations {
  std::vector<Lane> lanes;
  std::vector<DrivablePolygon> drivable;
  std::vector<std::vector<Eigen::Vector2d>> curbs;  // polylines along road edges
};

// nuPlan TrafficLightStatusType. NAVSIM's PDM-Closed only acts on kRed (pdm_observation.py).
enum class TrafficLightStatus { kGreen = 0, kYellow = 1, kRed = 2, kUnknown = 3 };
const char* trafficLightStatusName(TrafficLightStatus s);
TrafficLightStatus trafficLightStatusFromName(const std::string& s);  // throws Error on an unknown name

// The signal governing one lane connector in one frame (nuPlan TrafficLightStatusData /
// OpenScene traffic_lights: lane_connector_id + status).
struct TrafficLightState {
  int laneConnector = 0;  // a Lane id with connector = true
  TrafficLightStatus status = TrafficLightStatus::kUnknown;
};

// Everything annotated in one frame (evaluation / display only, never a training target).
struct FrameAnnotations {
  std::vector<AgentBox> agents;
  std::vector<int> routeRoadblocks;  // OpenScene roadblock_ids: the ego's route
  std::vector<TrafficLightState> trafficLights;  // empty where the log has none (dataset version 1)
};

// A camera's calibration as stored: intrinsics of the STORED image (already scaled / cropped, see
// docs/data-format.md) and the camera-to-ego transform (OpenCV camera frame).
struct CameraCalibration {
  std::string name;  // CAM_L0 / CAM_F0 / CAM_R0
  int width = 0, height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d camToEgo = Eigen::Matrix4d::Identity();
  // How the stored image relates to NAVSIM's raw 1920x1080: "raw" (crop still to apply) or
  // "transfuser_crop" (the crop l0/r0[28:-28, 416:-416], f0[28:-28] is already applied, then scaled).
  std::string layout = "transfuser_crop";
};

constexpr int kNumCameras = 3;
extern const std::array<const char*, kNumCameras> kCameraNames;  // CAM_L0, CAM_F0, CAM_R0

// One kept (2 Hz) frame of a log.
struct Frame {
  std::string token;  // 16 hex chars, unique over the dataset (OpenScene lidar_pc token)
  int64_t timestampUs = 0;
  EgoState ego;
  std::array<std::string, kNumCameras> cameraFiles;  // relative to the log folder, kCameraNames order
  std::string lidarFile;                             // relative to the log folder, float32 xyzi
  FrameAnnotations annotations;
};

// One log: a continuous drive, its map, its sensors' calibration, its frames.
struct Log {
  std::string name;
  std::string folder;  // absolute path of the log folder (set by the reader)
  std::string mapName;
  std::string scenario;  // the scenario type the generator drew for it ("" for imported logs)
  std::array<CameraCalibration, kNumCameras> cameras;
  Eigen::Matrix4d lidarToEgo = Eigen::Matrix4d::Identity();
  MapAnnotations map;
  std::vector<Frame> frames;
};

// A NAVSIM scene: 14 consecutive frames of one log; token = frames[3].token.
struct Scene {
  std::string token;
  std::shared_ptr<const Log> log;
  int firstFrame = 0;  // index into log->frames
  const Frame& frame(int i) const { return log->frames[static_cast<size_t>(firstFrame + i)]; }
  const Frame& current() const { return frame(kCurrentFrame); }
};

// Sliding-window scene cutting the NAVSIM way (frame_interval = 1): every window of 14 frames whose
// current frame has a route (has_route). Returns the first-frame indices.
std::vector<int> sliceScenes(const Log& log);

}  // namespace td::engine::data
