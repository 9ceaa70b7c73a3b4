// Input types of the PDM scorer (one scene, independent of the dataset format) and the metric-cache
// step that turns its 2 Hz annotations into the 10 Hz observation NAVSIM scores against.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/se2.hpp"
#include "engine/eval/geometry.hpp"

namespace td::engine::eval {

// NAVSIM's annotation classes (OpenScene gt_names).
enum class ObjectType {
  Vehicle,
  Pedestrian,
  Bicycle,
  TrafficCone,
  Barrier,
  CzoneSign,
  GenericObject
};
const char* objectTypeName(ObjectType t);
// Throws Error naming the unknown class.
ObjectType objectTypeFromName(const std::string& name);
// nuPlan AGENT_TYPES {vehicle, pedestrian, bicycle}: they move and have a velocity; the others are
// static objects (reference §1 NC: at-fault with a static object scores 0.5).
inline bool isAgentType(ObjectType t) {
  return t == ObjectType::Vehicle || t == ObjectType::Pedestrian || t == ObjectType::Bicycle;
}

// One annotated box, global frame. Velocity only matters for agents.
struct BoxState {
  double x = 0.0, y = 0.0, heading = 0.0, length = 0.0, width = 0.0, vx = 0.0, vy = 0.0;
};

constexpr int kNumFrames = 11;  // current frame + 10 future frames at 2 Hz (0..5 s)
constexpr double kFrameInterval = 0.5;

struct PdmTrack {
  std::string id;  // track token
  ObjectType type = ObjectType::Vehicle;
  std::array<std::optional<BoxState>, kNumFrames> frames;  // empty where not annotated
};

// Drivable map layers that make an ego corner "on the road" (reference §1 ego areas:
// ROADBLOCK, INTERSECTION, DRIVABLE_AREA, CARPARK_AREA).
enum class DrivableType { Roadblock, Intersection, DrivableArea, CarparkArea };

struct DrivablePolygon {
  std::string id;
  DrivableType type = DrivableType::Roadblock;
  Polygon polygon;
};

// A lane or lane connector: polygon (for MULTIPLE_LANES / ONCOMING), centreline, speed limit.
struct PdmLane {
  std::string id;
  bool connector = false;
  Polygon polygon;
  std::vector<Vec2> centreline;
  double speedLimit = 0.0;  // m/s; <= 0 means unknown (PDM-Closed falls back to 15 m/s)
};

struct PdmMap {
  std::vector<DrivablePolygon> drivable;
  std::vector<PdmLane> lanes;
  std::vector<std::string> routeLaneIds;  // on-route lanes and connectors
  std::vector<Vec2> routeCentreline;      // PDM centreline (concatenated route lane baselines)
};

// The ego at the current frame: rear-axle pose in the global frame, dynamics in the ego frame.
struct EgoInitialState {
  Pose2 rearAxle;
  double vx = 0.0, vy = 0.0, ax = 0.0, ay = 0.0;
};

struct PdmScene {
  std::string token;
  EgoInitialState ego;
  std::vector<PdmTrack> tracks;
  PdmMap map;
  // Lane connectors whose traffic light is red at the current frame (NAVSIM traffic_light_data of
  // iteration 0); see engine/eval/traffic_lights.hpp for how PDM-Closed uses them.
  std::vector<std::string> redLightConnectors;
};

// Throws InputError(token, problem) on NaN poses, empty polygons, a missing centreline, ...
void validateScene(const PdmScene& scene);

// ---- Metric cache (navsim/planning/metric_caching/metric_cache_processor.py) ----

constexpr int kNumObservationSteps = 51;  // 0..5 s at 10 Hz
constexpr double kObservationInterval = 0.1;

// One object at one 10 Hz step.
struct ObservedObject {
  int track = 0;  // index into PdmObservation::tracks
  Polygon corners;
  Vec2 centre = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();
  Aabb box;
};

struct ObservedTrack {
  std::string id;
  ObjectType type = ObjectType::Vehicle;
  // Speed of the track's first occurrence in the observation: NAVSIM's PDMObservation keeps the
  // first-seen object per token in `unique_objects` (pdm_observation.py, `if token not in
  // unique_objects`), and is_track_stopped in get_collision_type reads its velocity.
  double speed = 0.0;
};

struct PdmObservation {
  std::vector<ObservedTrack> tracks;
  std::vector<std::vector<ObservedObject>> steps;  // kNumObservationSteps (or more for forecasts)
};

// 2 Hz boxes -> 51 steps at 10 Hz: linear interpolation of x, y, heading (unwrapped) and velocity
// between annotated frames, box size of the first annotated frame throughout; no extrapolation
// beyond the first/last annotated frame; a track annotated in one frame only is held constant over
// the whole horizon (reference §1 Observation).
PdmObservation interpolateObservation(const std::vector<PdmTrack>& tracks);

// PDM-Closed's own planning observation: the current frame's boxes moved with constant velocity
// (agents) or held (static objects) for `steps` steps of 0.1 s.
PdmObservation constantVelocityObservation(const std::vector<PdmTrack>& tracks, int steps);

// Fast point queries against the drivable map and lanes.
class DrivableIndex {
 public:
  DrivableIndex() = default;
  explicit DrivableIndex(const PdmMap& map);

  // Any polygon of the four drivable types contains p.
  bool drivable(const Vec2& p) const;
  bool inIntersection(const Vec2& p) const;
  size_t numLanes() const { return m_lanes.size(); }
  bool inLane(size_t lane, const Vec2& p) const;
  bool laneOnRoute(size_t lane) const { return m_onRoute[lane]; }
  // Index of the on-route lane containing p, else the on-route lane whose centreline is nearest.
  std::optional<size_t> startingLane(const Vec2& p) const;
  const PdmLane& lane(size_t i) const { return m_lanes[i]; }

 private:
  struct Entry {
    PolygonIndex polygon;
    DrivableType type;
  };
  std::vector<Entry> m_drivable;
  std::vector<PdmLane> m_lanes;
  std::vector<PolygonIndex> m_lanePolygons;
  std::vector<bool> m_onRoute;
};

}  // namespace td::engine::eval
