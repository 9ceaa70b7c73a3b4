// World tests: determinism, the command rule, scene slicing, and the expert's safety over many logs.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/data/dataset.hpp"
#include "engine/world/geometry.hpp"
#include "engine/world/simulator.hpp"

using namespace td::engine;
using namespace td::engine::world;

TEST(World, SameSeedSameLog) {
  WorldParams p;
  p.duration = 8;
  const auto a = simulateLog(p, Scenario::kTurnLeft, 42, "log_a");
  const auto b = simulateLog(p, Scenario::kTurnLeft, 42, "log_a");
  EXPECT_EQ(data::logToJson(a.log).dump(), data::logToJson(b.log).dump());
  const auto c = simulateLog(p, Scenario::kTurnLeft, 43, "log_a");
  EXPECT_NE(data::logToJson(a.log).dump(), data::logToJson(c.log).dump());
}

TEST(World, CommandRule) {
  // NAVSIM: lateral >= 2 m -> left, <= -2 m -> right, else forward (boundaries inclusive).
  EXPECT_EQ(commandFromLateral(2.0), data::DrivingCommand::kLeft);
  EXPECT_EQ(commandFromLateral(1.99), data::DrivingCommand::kForward);
  EXPECT_EQ(commandFromLateral(-1.99), data::DrivingCommand::kForward);
  EXPECT_EQ(commandFromLateral(-2.0), data::DrivingCommand::kRight);
  EXPECT_EQ(commandFromLateral(-7.5), data::DrivingCommand::kRight);
}

TEST(World, TurnsGiveTurnCommands) {
  WorldParams p;
  p.duration = 20;
  int left = 0, right = 0;
  for (uint64_t s = 0; s < 3; ++s) {
    for (const auto& f : simulateLog(p, Scenario::kTurnLeft, 100 + s, "l").log.frames)
      left += f.ego.command == data::DrivingCommand::kLeft;
    for (const auto& f : simulateLog(p, Scenario::kTurnRight, 200 + s, "r").log.frames) {
      right += f.ego.command == data::DrivingCommand::kRight;
      EXPECT_NE(f.ego.command, data::DrivingCommand::kLeft);
    }
  }
  EXPECT_GT(left, 0);
  EXPECT_GT(right, 0);
}

TEST(World, SlicingIsNavsimSlidingWindow) {
  WorldParams p;
  p.duration = 10;  // 21 frames -> 21 - 14 + 1 = 8 scenes
  auto sim = simulateLog(p, Scenario::kFollow, 7, "s");
  ASSERT_EQ(sim.log.frames.size(), 21u);
  auto starts = data::sliceScenes(sim.log);
  ASSERT_EQ(starts.size(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(starts[static_cast<size_t>(i)], i);
  // A frame without a route drops exactly the window whose CURRENT frame it is.
  sim.log.frames[5].annotations.routeRoadblocks.clear();
  starts = data::sliceScenes(sim.log);
  ASSERT_EQ(starts.size(), 7u);
  for (int s : starts) EXPECT_NE(s + data::kCurrentFrame, 5);
  // Frame timing: 2 Hz.
  EXPECT_EQ(sim.log.frames[1].timestampUs - sim.log.frames[0].timestampUs, 500000);
}

TEST(World, ExpertStaysOnRoadAndNeverCollides) {
  WorldParams p;
  p.duration = 20;
  int logs = 0, moving = 0;
  for (uint64_t seed = 1; seed <= 45; ++seed) {
    const Scenario sc = static_cast<Scenario>(seed % kNumScenarios);
    const auto sim = simulateLog(p, sc, seed * 7919, "log");
    ++logs;
    for (size_t fi = 0; fi < sim.log.frames.size(); ++fi) {
      const auto& f = sim.log.frames[fi];
      const Pose2 c = EgoVehicle::center(f.ego.pose);
      for (const auto& corner : boxCorners(c, EgoVehicle::kLength, EgoVehicle::kWidth)) {
        bool inside = false;
        for (const auto& d : sim.log.map.drivable) inside = inside || pointInPolygon(corner, d.polygon);
        EXPECT_TRUE(inside) << scenarioName(sc) << " seed " << seed << " frame " << fi << " corner off road";
      }
      for (const auto& a : f.annotations.agents)
        EXPECT_FALSE(boxesOverlap(c, EgoVehicle::kLength, EgoVehicle::kWidth, a.pose, a.length, a.width))
            << scenarioName(sc) << " seed " << seed << " frame " << fi << " collides with " << a.track;
      // Comfort: NAVSIM bounds on the expert's recorded dynamics.
      EXPECT_LT(f.ego.ax, 2.40);
      EXPECT_GT(f.ego.ax, -4.05);
      EXPECT_LT(std::abs(f.ego.ay), 4.89) << scenarioName(sc) << " seed " << seed;
      moving += f.ego.vx > 1.0;
    }
  }
  EXPECT_EQ(logs, 45);
  EXPECT_GT(moving, 45 * 41 / 2);  // the expert mostly drives
}
