// Red traffic lights in PDM-Closed's observation (NAVSIM v1.1 pdm_observation.py): hand-computed
// gaps, which connectors count, PDM-Closed stopping at a red connector and driving through a green
// one, and the Scene adapter passing a generated log's lights on.
#include <gtest/gtest.h>

#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_closed.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/traffic_lights.hpp"
#include "engine/world/simulator.hpp"
#include "scene_fixtures.hpp"

using namespace td::engine;
using namespace td::engine::eval;
using namespace td::engine::eval::test;

namespace {
Polygon rect(double x0, double y0, double x1, double y1) {
  return Polygon{Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
}
// straightRoad plus an on-route connector over x in [30, 50] (the junction).
PdmScene roadWithConnector(double speed, bool red) {
  PdmScene s = straightRoad(speed);
  s.map.lanes.push_back({"conn", true, rect(30, -1.75, 50, 1.75), {Vec2(30, 0), Vec2(50, 0)}, 15.0});
  s.map.routeLaneIds.push_back("conn");
  if (red) s.redLightConnectors = {"conn"};
  return s;
}
}  // namespace

TEST(TrafficLights, GapToTheRedConnector) {
  const Polyline path({Vec2(0, 0), Vec2(300, 0)});
  const double front = kEgoRearAxleToCentre + kEgoHalfLength;  // 4.049 m ahead of the rear axle
  // Ahead: the near edge at x = 30.
  auto g = redLightGap(path, 0.0, {rect(30, -1.75, 50, 1.75)}, 60.0);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(*g, 30.0 - front, 1e-9);
  // Centroid behind the rear axle: dropped, as NAVSIM drops objects with progress <= the ego's.
  EXPECT_FALSE(redLightGap(path, 0.0, {rect(-20, -1.75, -5, 1.75)}, 60.0).has_value());
  // Already over it (centroid ahead): gap 0, PDM-Closed brakes.
  g = redLightGap(path, 0.0, {rect(2, -1.75, 22, 1.75)}, 60.0);
  ASSERT_TRUE(g.has_value());
  EXPECT_DOUBLE_EQ(*g, 0.0);
  // Beyond the lookahead.
  EXPECT_FALSE(redLightGap(path, 0.0, {rect(100, -1.75, 120, 1.75)}, 60.0).has_value());
  // The nearest of two.
  g = redLightGap(path, 10.0, {rect(80, -1.75, 90, 1.75), rect(40, -1.75, 60, 1.75)}, 100.0);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(*g, 40.0 - 10.0 - front, 1e-9);
}

TEST(TrafficLights, OnlyRedOnRouteConnectors) {
  PdmScene s = roadWithConnector(10.0, true);
  EXPECT_EQ(redLightPolygons(s).size(), 1u);
  s.map.routeLaneIds = {"ego_lane"};  // connector off the route
  EXPECT_TRUE(redLightPolygons(s).empty());
  s = roadWithConnector(10.0, false);
  EXPECT_TRUE(redLightPolygons(s).empty());
  s.redLightConnectors = {"ego_lane"};  // a red "light" on a plain lane is not a connector
  EXPECT_TRUE(redLightPolygons(s).empty());
}

TEST(TrafficLights, PdmClosedStopsAtRedDrivesAtGreen) {
  const double front = kEgoRearAxleToCentre + kEgoHalfLength;
  {
    const MetricCache c = buildMetricCache(roadWithConnector(10.0, true));
    const auto& last = c.pdmClosed.states.back();
    EXPECT_LT(last.x + front, 30.0) << "PDM-Closed entered the red connector";
    EXPECT_LT(last.vx, 4.0);  // braking (IDM, at most 3 m/s^2) from 10 m/s
    // The scorer does not count the red light as an object (NAVSIM skips red_light tokens).
    const PdmResult r = scoreTrajectory(c, posesFromStates(c.ego, c.pdmClosed.states));
    EXPECT_EQ(r.noAtFaultCollision, 1.0);
  }
  {
    const MetricCache c = buildMetricCache(roadWithConnector(10.0, false));
    EXPECT_GT(c.pdmClosed.states.back().x, 35.0);
  }
}

// A generated red_light_start log: the adapter reports the red connectors of the current frame
// and PDM-Closed, which sees the lights of that frame only (NAVSIM's iteration 0), stays put.
TEST(TrafficLights, GeneratedRedLightReachesPdmClosed) {
  world::WorldParams wp;
  wp.duration = 8.0;
  const auto sim = world::simulateLog(wp, world::Scenario::kRedLightStart, 11, "log");
  auto log = std::make_shared<const data::Log>(sim.log);
  data::Scene scene;
  scene.log = log;
  scene.firstFrame = 0;
  scene.token = scene.current().token;
  const auto& j = sim.net.junctions.front();
  const bool redNow = j.signal(true, data::kCurrentFrame * data::kFrameInterval) == data::TrafficLightStatus::kRed;
  const PdmScene p = pdmSceneFromScene(scene);
  const std::string fwd = std::to_string(world::laneIdOf(j.roadblock, 1, 0));
  bool listed = false;
  for (const auto& id : p.redLightConnectors) listed = listed || id == fwd;
  EXPECT_EQ(listed, redNow);
  if (redNow && scene.current().ego.vx < 0.1) {
    const MetricCache c = buildMetricCache(p);
    const auto poses = posesFromStates(c.ego, c.pdmClosed.states);
    EXPECT_LT(poses.back().x, 1.0);
  }
}
