// PDM scene validation, the 10 Hz observation (metric cache) and the drivable-map point index.
#include "engine/eval/pdm_scene.hpp"

#include <cmath>

#include "engine/core/error.hpp"

namespace td::engine::eval {

namespace {
constexpr const char* kTypeNames[] = {"vehicle", "pedestrian", "bicycle",       "traffic_cone",
                                      "barrier", "czone_sign", "generic_object"};

bool finite(const BoxState& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.heading) &&
         std::isfinite(b.length) && std::isfinite(b.width) && std::isfinite(b.vx) &&
         std::isfinite(b.vy);
}

ObservedObject makeObject(int track, const BoxState& b, bool agent) {
  ObservedObject o;
  o.track = track;
  o.corners = boxCorners(b.x, b.y, b.heading, b.length, b.width);
  o.centre = Vec2(b.x, b.y);
  o.velocity = agent ? Vec2(b.vx, b.vy) : Vec2::Zero();  // reference §1: only agents have velocity
  o.box = Aabb::of(o.corners);
  return o;
}

// The speed of each track's first occurrence, scanning the steps in time order: NAVSIM's
// PDMObservation.update_detections_tracks keeps `if token not in unique_objects` (the first-seen
// object per token), and get_collision_type / is_track_stopped read the velocity from there.
void fillTrackSpeeds(PdmObservation& obs) {
  std::vector<bool> seen(obs.tracks.size(), false);
  for (const auto& step : obs.steps) {
    for (const ObservedObject& o : step) {
      if (seen[o.track]) continue;
      seen[o.track] = true;
      obs.tracks[o.track].speed = o.velocity.norm();
    }
  }
}
}  // namespace

const char* objectTypeName(ObjectType t) {
  return kTypeNames[static_cast<int>(t)];
}

ObjectType objectTypeFromName(const std::string& name) {
  for (int i = 0; i < 7; ++i) {
    if (name == kTypeNames[i]) return static_cast<ObjectType>(i);
  }
  throw Error("unknown object type '" + name +
              "' (expected vehicle, pedestrian, bicycle, traffic_cone, barrier, czone_sign or "
              "generic_object)");
}

void validateScene(const PdmScene& scene) {
  const std::string& tok = scene.token.empty() ? std::string("<scene without token>") : scene.token;
  const auto& e = scene.ego;
  if (!std::isfinite(e.rearAxle.x) || !std::isfinite(e.rearAxle.y) ||
      !std::isfinite(e.rearAxle.heading) || !std::isfinite(e.vx) || !std::isfinite(e.vy) ||
      !std::isfinite(e.ax) || !std::isfinite(e.ay))
    throw InputError(tok, "initial ego state is not finite");
  for (const PdmTrack& t : scene.tracks) {
    int n = 0;
    for (const auto& f : t.frames) {
      if (!f) continue;
      ++n;
      if (!finite(*f)) throw InputError(tok, "track '" + t.id + "' has a non-finite box");
      if (f->length <= 0.0 || f->width <= 0.0)
        throw InputError(tok, "track '" + t.id + "' has a box with non-positive size");
    }
    if (n == 0) throw InputError(tok, "track '" + t.id + "' has no annotated frame");
  }
  for (const DrivablePolygon& d : scene.map.drivable) {
    if (d.polygon.size() < 3)
      throw InputError(tok, "drivable polygon '" + d.id + "' has fewer than 3 vertices");
  }
  for (const PdmLane& l : scene.map.lanes) {
    if (l.polygon.size() < 3)
      throw InputError(tok, "lane '" + l.id + "' has fewer than 3 vertices");
  }
  if (Polyline(scene.map.routeCentreline).length() < 1e-6)
    throw InputError(tok, "route centreline has fewer than 2 distinct points (EP needs it)");
}

PdmObservation interpolateObservation(const std::vector<PdmTrack>& tracks) {
  PdmObservation obs;
  obs.steps.resize(kNumObservationSteps);
  for (size_t ti = 0; ti < tracks.size(); ++ti) {
    const PdmTrack& track = tracks[ti];
    const bool agent = isAgentType(track.type);
    obs.tracks.push_back({track.id, track.type, 0.0});
    std::vector<int> idx;
    std::vector<BoxState> boxes;
    for (int f = 0; f < kNumFrames; ++f) {
      if (track.frames[f]) {
        idx.push_back(f);
        boxes.push_back(*track.frames[f]);
      }
    }
    if (idx.empty()) continue;
    // Unwrap headings so the interpolation takes the short way round (np.unwrap).
    for (size_t k = 1; k < boxes.size(); ++k)
      boxes[k].heading = boxes[k - 1].heading + wrapAngle(boxes[k].heading - boxes[k - 1].heading);
    if (idx.size() == 1) {
      for (auto& step : obs.steps)
        step.push_back(makeObject(static_cast<int>(ti), boxes[0], agent));
      continue;
    }
    // Steps are 1/5 of a frame apart: step k sits at frame k/5.
    for (int k = 0; k < kNumObservationSteps; ++k) {
      const int lo5 = idx.front() * 5, hi5 = idx.back() * 5;
      if (k < lo5 || k > hi5) continue;
      size_t j = 0;  // bracket: idx[j]*5 <= k <= idx[j+1]*5; ends by k <= hi5
      while (idx[j + 1] * 5 < k) ++j;
      const double a = (k - idx[j] * 5.0) / ((idx[j + 1] - idx[j]) * 5.0);
      const BoxState& p = boxes[j];
      const BoxState& q = boxes[j + 1];
      BoxState b;
      b.x = p.x + a * (q.x - p.x);
      b.y = p.y + a * (q.y - p.y);
      b.heading = wrapAngle(p.heading + a * (q.heading - p.heading));
      // The box size of the track's first annotated frame at every step
      // (metric_cache_processor._interpolate_gt_observation builds each OrientedBox from
      // unique_detection_tracks[token].box.length / width).
      b.length = boxes[0].length;
      b.width = boxes[0].width;
      b.vx = p.vx + a * (q.vx - p.vx);
      b.vy = p.vy + a * (q.vy - p.vy);
      obs.steps[k].push_back(makeObject(static_cast<int>(ti), b, agent));
    }
  }
  fillTrackSpeeds(obs);
  return obs;
}

PdmObservation constantVelocityObservation(const std::vector<PdmTrack>& tracks, int steps) {
  PdmObservation obs;
  obs.steps.resize(steps);
  for (size_t ti = 0; ti < tracks.size(); ++ti) {
    const PdmTrack& track = tracks[ti];
    obs.tracks.push_back({track.id, track.type, 0.0});
    if (!track.frames[0]) continue;  // PDM-Closed only sees what is detected now
    const bool agent = isAgentType(track.type);
    for (int k = 0; k < steps; ++k) {
      BoxState b = *track.frames[0];
      if (agent) {
        b.x += b.vx * k * kObservationInterval;
        b.y += b.vy * k * kObservationInterval;
      }
      obs.steps[k].push_back(makeObject(static_cast<int>(ti), b, agent));
    }
  }
  fillTrackSpeeds(obs);
  return obs;
}

DrivableIndex::DrivableIndex(const PdmMap& map) : m_lanes(map.lanes) {
  for (const DrivablePolygon& d : map.drivable)
    m_drivable.push_back({PolygonIndex(d.polygon), d.type});
  for (const PdmLane& l : m_lanes) {
    m_lanePolygons.emplace_back(l.polygon);
    bool on = false;
    for (const std::string& id : map.routeLaneIds) on = on || id == l.id;
    m_onRoute.push_back(on);
  }
}

bool DrivableIndex::drivable(const Vec2& p) const {
  for (const Entry& e : m_drivable) {
    if (e.polygon.contains(p)) return true;
  }
  return false;
}

bool DrivableIndex::inIntersection(const Vec2& p) const {
  for (const Entry& e : m_drivable) {
    if (e.type == DrivableType::Intersection && e.polygon.contains(p))
      return true;
  }
  return false;
}

bool DrivableIndex::inLane(size_t lane, const Vec2& p) const {
  return m_lanePolygons[lane].contains(p);
}

std::optional<size_t> DrivableIndex::startingLane(const Vec2& p) const {
  std::optional<size_t> nearest;
  double best = 1e300;
  for (size_t i = 0; i < m_lanes.size(); ++i) {
    if (!m_onRoute[i]) continue;
    if (inLane(i, p)) return i;
    Polyline c(m_lanes[i].centreline);
    if (!c.valid()) continue;
    const double d = (c.interpolate(c.project(p)).position() - p).norm();
    if (d < best) {
      best = d;
      nearest = i;
    }
  }
  return nearest;
}

}  // namespace td::engine::eval
