// World tests: determinism, the command rule, scene slicing, and the expert's safety over many
// logs.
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
        for (const auto& d : sim.log.map.drivable)
          inside = inside || pointInPolygon(corner, d.polygon);
        EXPECT_TRUE(inside) << scenarioName(sc) << " seed " << seed << " frame " << fi
                            << " corner off road";
      }
      for (const auto& a : f.annotations.agents)
        EXPECT_FALSE(
            boxesOverlap(c, EgoVehicle::kLength, EgoVehicle::kWidth, a.pose, a.length, a.width))
            << scenarioName(sc) << " seed " << seed << " frame " << fi << " collides with "
            << a.track;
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

// Roads are laid out with transition curves: along every scenario's route the curvature changes
// gradually (a plain arc joined to a straight steps by 1/R, >= 0.014 for R <= 70 m; a 90 degree
// junction arc by ~0.1), and even the innermost lane of a turn keeps a turnable radius.
TEST(World, RouteCurvatureHasNoSteps) {
  for (int s = 0; s < kNumScenarios; ++s) {
    Rng rng(77 + s);
    RoadParams rp;
    rp.scenario = static_cast<Scenario>(s);
    const RoadNetwork net = generateRoadNetwork(rp, rng);
    double worstStep = 0.0, worstKappa = 0.0;
    for (double u = 1.0; u < net.route.length() - 1.0; u += 0.5) {
      worstStep =
          std::max(worstStep, std::abs(net.route.curvature(u + 0.5) - net.route.curvature(u)));
      // The tightest lane: a right turn's outermost forward lane, (lanes - 0.5) w inside.
      const double k = std::abs(net.route.curvature(u));
      worstKappa =
          std::max(worstKappa, k / std::max(1e-9, 1.0 - k * (net.lanes - 0.5) * net.laneWidth));
    }
    EXPECT_LT(worstStep, 0.006) << scenarioName(rp.scenario);
    EXPECT_LT(worstKappa, 1.0 / 9.5)
        << scenarioName(rp.scenario);  // kMinTurnRadius = 10 m, sampled
  }
}

// A junction turn starts on the entry edge and ends on the exit arm: centre + halfSize along the
// exit direction, heading turned by exactly 90 degrees, whatever the corner radius scaling.
TEST(World, JunctionTurnEndsOnTheExitArm) {
  for (Scenario sc : {Scenario::kTurnLeft, Scenario::kTurnRight}) {
    for (uint64_t seed : {3u, 4u, 5u}) {
      Rng rng(seed);
      RoadParams rp;
      rp.scenario = sc;
      const RoadNetwork net = generateRoadNetwork(rp, rng);
      ASSERT_EQ(net.junctions.size(), 1u);
      const Junction& j = net.junctions[0];
      const double exitHeading = j.heading + j.turn * kPi / 2;
      const Vec2 expected =
          j.center + j.halfSize * Vec2(std::cos(exitHeading), std::sin(exitHeading));
      EXPECT_LT((net.route.point(j.uExit) - expected).norm(), 0.05)
          << scenarioName(sc) << " seed " << seed;
      EXPECT_NEAR(wrapAngle(net.route.heading(j.uExit + 1.0) - exitHeading), 0.0, 0.01);
      EXPECT_GE(j.halfSize, net.halfWidth() + 6.0);
    }
  }
}

// The drivable area is the paved surface: lanes plus the shoulder up to the kerb, not beyond.
TEST(World, DrivableAreaIncludesTheShoulder) {
  Rng rng(11);
  RoadParams rp;
  rp.scenario = Scenario::kFollow;
  const RoadNetwork net = generateRoadNetwork(rp, rng);
  ASSERT_GT(net.shoulder, 0.5);
  EXPECT_DOUBLE_EQ(net.kerbOffset(), net.halfWidth() + net.shoulder);
  for (double side : {-1.0, 1.0}) {
    EXPECT_TRUE(
        net.drivable(net.route.offsetPoint(30.0, side * (net.halfWidth() + net.shoulder - 0.1))));
    EXPECT_FALSE(net.drivable(net.route.offsetPoint(30.0, side * (net.kerbOffset() + 0.3))));
  }
}
