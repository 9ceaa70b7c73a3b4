// Hand-built PDM scenes for the eval tests: a straight two-lane road along +x.
#pragma once
#include "engine/eval/pdm_scene.hpp"

namespace td::engine::eval::test {

// Ego lane y in [-1.75, 1.75] (on route), left lane y in [1.75, 5.25] (not on route), one roadblock
// covering both, x in [-100, 300]. Ego rear axle at the origin heading +x.
inline PdmScene straightRoad(double egoSpeed) {
  PdmScene s;
  s.token = "straight";
  s.ego.rearAxle = Pose2(0.0, 0.0, 0.0);
  s.ego.vx = egoSpeed;
  auto rect = [](double x0, double y0, double x1, double y1) {
    return Polygon{Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
  };
  s.map.drivable.push_back({"rb0", DrivableType::Roadblock, rect(-100, -1.75, 300, 5.25)});
  s.map.lanes.push_back(
      {"ego_lane", false, rect(-100, -1.75, 300, 1.75), {Vec2(-100, 0), Vec2(300, 0)}, 15.0});
  s.map.lanes.push_back(
      {"left_lane", false, rect(-100, 1.75, 300, 5.25), {Vec2(300, 3.5), Vec2(-100, 3.5)}, 15.0});
  s.map.routeLaneIds = {"ego_lane"};
  s.map.routeCentreline = {Vec2(-100, 0), Vec2(300, 0)};
  return s;
}

// A track with the same box in every frame, moving with (vx, vy) between frames.
inline PdmTrack movingTrack(const std::string& id, ObjectType type, double x, double y,
                            double heading, double length, double width, double vx, double vy) {
  PdmTrack t;
  t.id = id;
  t.type = type;
  for (int f = 0; f < kNumFrames; ++f) {
    BoxState b;
    b.x = x + vx * f * kFrameInterval;
    b.y = y + vy * f * kFrameInterval;
    b.heading = heading;
    b.length = length;
    b.width = width;
    b.vx = vx;
    b.vy = vy;
    t.frames[f] = b;
  }
  return t;
}

// Ego-frame poses at 0.5 s for a motion along x given x(t).
template <class F>
std::vector<Pose2> alongX(F xOfT) {
  std::vector<Pose2> p;
  for (int k = 1; k <= 8; ++k) p.emplace_back(xOfT(0.5 * k), 0.0, 0.0);
  return p;
}

}  // namespace td::engine::eval::test
