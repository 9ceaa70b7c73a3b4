// Tests of the Scene -> PdmScene adapter: hand-built lane graphs for the route search, direct
// copies, the expert's poses, and generated world scenes scored with their logged future.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "engine/data/scene.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/trajectory.hpp"
#include "engine/world/simulator.hpp"

using namespace td::engine;
using namespace td::engine::eval;

namespace {

std::vector<Eigen::Vector2d> rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

data::Lane lane(int id, int roadblock, double x0, double x1, double y, std::vector<int> succ) {
  data::Lane l;
  l.id = id;
  l.roadblock = roadblock;
  l.centerline = {{x0, y}, {0.5 * (x0 + x1), y}, {x1, y}};
  l.polygon = rect(x0, y - 1.75, x1, y + 1.75);
  l.successors = std::move(succ);
  return l;
}

// Roadblock 1: lanes 10 (y = 0) and 11 (y = 3.5) over x in [0, 50]. Lane 10 continues into
// roadblock 2 as lane 20 (x 50..100) or lane 21 (x 50..70, shorter), and into lane 40 of roadblock
// 9 (off route). Lane 20 continues into lane 30 of roadblock 3 (x 100..160).
data::MapAnnotations laneGraph() {
  data::MapAnnotations m;
  m.lanes.push_back(lane(10, 1, 0, 50, 0, {20, 21, 40}));
  m.lanes.push_back(lane(11, 1, 0, 50, 3.5, {}));
  m.lanes.push_back(lane(20, 2, 50, 100, 0, {30}));
  m.lanes.push_back(lane(21, 2, 50, 70, -3.5, {}));
  m.lanes.push_back(lane(30, 3, 100, 160, 0, {}));
  m.lanes.push_back(lane(40, 9, 50, 80, 7.0, {}));
  data::DrivablePolygon d1{1, false, rect(0, -1.75, 50, 5.25)};
  data::DrivablePolygon d2{2, true, rect(50, -5.25, 100, 1.75)};
  data::DrivablePolygon d3{3, false, rect(100, -1.75, 160, 1.75)};
  m.drivable = {d1, d2, d3};
  return m;
}

}  // namespace

TEST(FromScene, StartingLaneByPolygonHeadingThenNearest) {
  const auto m = laneGraph();
  const std::vector<int> route = {1, 2, 3};
  EXPECT_EQ(startingLane(m, route, Pose2(10, 0.5, 0.1)), 0);  // inside lane 10, aligned
  EXPECT_EQ(startingLane(m, route, Pose2(10, 3.0, 0.0)), 1);  // inside lane 11
  // Inside lane 11 but facing backwards: no polygon candidate, nearest centreline is lane 11's.
  EXPECT_EQ(startingLane(m, route, Pose2(10, 3.0, kPi)), 1);
  // Outside every polygon, 1 m above lane 11's edge: nearest centreline.
  EXPECT_EQ(startingLane(m, route, Pose2(20, 6.25, 0.0)), 1);
  // Lane 40 (roadblock 9) is never a start: the nearest on-route lane is lane 20 (y 0, 7 m away)
  // rather than 11 (x ends at 50, point (60, 7) is 10.6 m from (50, 3.5)).
  EXPECT_EQ(startingLane(m, route, Pose2(60, 7.0, 0.0)), 2);
  EXPECT_EQ(startingLane(m, {}, Pose2(10, 0, 0)), -1);
}

TEST(FromScene, RoutePlanFollowsSuccessorsToTheLastRouteRoadblock) {
  const auto m = laneGraph();
  EXPECT_EQ(routeLanePlan(m, {1, 2, 3}, Pose2(10, 0, 0)), (std::vector<int>{10, 20, 30}));
  // Target roadblock 4 unreachable: the deepest expanded lanes are 20 and 21 (depth 1), 21 is the
  // shorter one; lane 30 is not on this route.
  EXPECT_EQ(routeLanePlan(m, {1, 2, 4}, Pose2(10, 0, 0)), (std::vector<int>{10, 21}));
  // Starting in lane 11, which has no successor: the plan is that lane alone.
  EXPECT_EQ(routeLanePlan(m, {1, 2, 3}, Pose2(10, 3.5, 0)), (std::vector<int>{11}));
  // The route starts at roadblock 2 when the ego is already there.
  EXPECT_EQ(routeLanePlan(m, {2, 3}, Pose2(60, 0, 0)), (std::vector<int>{20, 30}));

  const auto c = routeCentreline(m, {1, 2, 3}, Pose2(10, 0, 0));
  // 3 vertices per lane, the shared end points (50, 0) and (100, 0) dropped once each: 7 points.
  ASSERT_EQ(c.size(), 7u);
  EXPECT_DOUBLE_EQ(c.front().x(), 0.0);
  EXPECT_DOUBLE_EQ(c[2].x(), 50.0);
  EXPECT_DOUBLE_EQ(c[3].x(), 75.0);
  EXPECT_DOUBLE_EQ(c.back().x(), 160.0);
  EXPECT_DOUBLE_EQ(Polyline(c).length(), 160.0);
}

TEST(FromScene, CopiesEgoTracksMapAndExpert) {
  auto log = std::make_shared<data::Log>();
  log->map = laneGraph();
  log->map.lanes[2].speedLimit = 12.5;  // lane 20; the others stay unknown (0)
  log->scenario = "follow";
  for (int i = 0; i < data::kSceneFrames; ++i) {
    data::Frame f;
    f.token = "tok" + std::to_string(i);
    // The ego drives along +x at 4 m/s (2 m per frame), turning 0.1 rad per frame after frame 3.
    f.ego.pose = Pose2(2.0 * i, 0.0, i > 3 ? 0.1 * (i - 3) : 0.0);
    f.ego.vx = 4.0;
    f.ego.vy = 0.25;
    f.ego.ax = -0.5;
    f.ego.ay = 0.125;
    f.annotations.routeRoadblocks = {1, 2, 3};
    data::AgentBox a;
    a.track = "car";
    a.type = data::AgentType::kVehicle;
    a.pose = Pose2(30.0 + i, 0.0, 0.0);
    a.length = 4.0;
    a.width = 2.0;
    a.vx = 2.0;
    if (i == 3 || i == 4 || i == 13) f.annotations.agents.push_back(a);
    data::AgentBox cone;
    cone.track = "cone";
    cone.type = data::AgentType::kTrafficCone;
    cone.pose = Pose2(40, -1, 0.5);
    cone.length = cone.width = 0.4;
    if (i == 0 || i == 7) f.annotations.agents.push_back(cone);  // frame 0 is history: ignored
    log->frames.push_back(f);
  }
  data::Scene scene;
  scene.log = log;
  scene.firstFrame = 0;
  scene.token = scene.current().token;

  const PdmScene p = pdmSceneFromScene(scene);
  EXPECT_EQ(p.token, "tok3");
  EXPECT_DOUBLE_EQ(p.ego.rearAxle.x, 6.0);
  EXPECT_DOUBLE_EQ(p.ego.vx, 4.0);
  EXPECT_DOUBLE_EQ(p.ego.vy, 0.25);
  EXPECT_DOUBLE_EQ(p.ego.ax, -0.5);
  EXPECT_DOUBLE_EQ(p.ego.ay, 0.125);

  ASSERT_EQ(p.tracks.size(), 2u);
  EXPECT_EQ(p.tracks[0].id, "car");
  EXPECT_EQ(p.tracks[0].type, ObjectType::Vehicle);
  // Scene frames 3, 4 and 13 are the track's frames 0, 1 and 10.
  for (int f = 0; f < kNumFrames; ++f)
    EXPECT_EQ(p.tracks[0].frames[f].has_value(), f == 0 || f == 1 || f == 10) << f;
  EXPECT_DOUBLE_EQ(p.tracks[0].frames[10]->x, 43.0);
  EXPECT_DOUBLE_EQ(p.tracks[0].frames[1]->vx, 2.0);
  EXPECT_DOUBLE_EQ(p.tracks[0].frames[1]->length, 4.0);
  EXPECT_EQ(p.tracks[1].id, "cone");
  EXPECT_EQ(p.tracks[1].type, ObjectType::TrafficCone);
  EXPECT_TRUE(p.tracks[1].frames[4].has_value());  // scene frame 7
  EXPECT_DOUBLE_EQ(p.tracks[1].frames[4]->heading, 0.5);

  ASSERT_EQ(p.map.drivable.size(), 3u);
  EXPECT_EQ(p.map.drivable[0].type, DrivableType::Roadblock);
  EXPECT_EQ(p.map.drivable[1].type, DrivableType::Intersection);
  EXPECT_EQ(p.map.drivable[1].id, "2");
  ASSERT_EQ(p.map.lanes.size(), 6u);
  EXPECT_EQ(p.map.routeLaneIds, (std::vector<std::string>{"10", "11", "20", "21", "30"}));
  EXPECT_EQ(p.map.routeCentreline.size(), 7u);
  EXPECT_DOUBLE_EQ(p.map.lanes[2].speedLimit, 12.5);  // copied for PDM-Closed's IDM target
  EXPECT_DOUBLE_EQ(p.map.lanes[0].speedLimit, 0.0);   // unknown -> its 15 m/s fallback

  // Expert: frame 4 is 2 m ahead, heading 0.1; frame 11 is 16 m ahead along x, heading 0.8.
  const auto e = expertPoses(scene);
  ASSERT_EQ(e.size(), 8u);
  EXPECT_NEAR(e[0].x, 2.0, 1e-12);
  EXPECT_NEAR(e[0].y, 0.0, 1e-12);
  EXPECT_NEAR(e[0].heading, 0.1, 1e-12);
  EXPECT_NEAR(e[7].x, 16.0, 1e-12);
  EXPECT_NEAR(e[7].heading, 0.8, 1e-12);
}

// Generated scenes of every scenario type: the ego starts on the drivable area, the route
// centreline passes under it, and the logged future is collision-free and stays on the road.
TEST(FromScene, GeneratedScenesExpertIsSafe) {
  world::WorldParams wp;
  wp.duration = 9.0;  // 19 frames -> 6 scenes per log
  int scenes = 0;
  for (int s = 0; s < world::kNumScenarios; ++s) {
    const auto scenario = static_cast<world::Scenario>(s);
    const auto sim = world::simulateLog(wp, scenario, 1000 + s, "log");
    auto log = std::make_shared<const data::Log>(sim.log);
    for (int first : data::sliceScenes(*log)) {
      data::Scene scene;
      scene.log = log;
      scene.firstFrame = first;
      scene.token = scene.current().token;
      const PdmScene p = pdmSceneFromScene(scene);
      const std::string where =
          std::string(world::scenarioName(scenario)) + " scene " + scene.token;
      const DrivableIndex map(p.map);
      const EgoState ego = initialEgoState(p.ego);
      for (const Vec2& c : egoFootprint(ego)) EXPECT_TRUE(map.drivable(c)) << where;
      const Polyline centre(p.map.routeCentreline);
      ASSERT_TRUE(centre.valid()) << where;
      const Vec2 rear = p.ego.rearAxle.position();
      EXPECT_LT((centre.interpolate(centre.project(rear)).position() - rear).norm(), 2.0) << where;
      const MetricCache cache = buildMetricCache(p);
      const PdmResult r = scoreTrajectory(cache, expertPoses(scene), "expert");
      EXPECT_EQ(r.noAtFaultCollision, 1.0) << where;
      EXPECT_EQ(r.drivableAreaCompliance, 1.0) << where;
      ++scenes;
    }
  }
  EXPECT_GE(scenes, world::kNumScenarios * 5);
}
