// World v2 tests: the signal cycle, each new event actually happening and the expert handling it
// (stops at red, restarts at green, waits for a gap, passes a blockage), no two road users ever
// overlapping, and the traffic-light fields round-tripping through the log JSON.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <map>
#include <optional>
#include <set>

#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/world/geometry.hpp"
#include "engine/world/log_generator.hpp"
#include "engine/world/sensors.hpp"
#include "engine/world/simulator.hpp"

using namespace td::engine;
using namespace td::engine::world;
using data::TrafficLightStatus;

namespace {

SimulatedLog sim20(Scenario sc, uint64_t seed) {
  WorldParams p;
  p.duration = 20;
  return simulateLog(p, sc, seed, "log");
}

// Route arc length of the ego's front bumper in frame i.
double egoFrontU(const SimulatedLog& s, size_t i) {
  const Pose2& pose = s.log.frames[i].ego.pose;
  const Pose2 front = pose.compose(Pose2(EgoVehicle::kFrontLength, 0, 0));
  return s.net.route.project(front.position()).first;
}

// The light the route axis shows at the first junction, read from the frame's annotations.
std::optional<TrafficLightStatus> routeLight(const SimulatedLog& s, size_t i, int roadblock) {
  for (const auto& t : s.log.frames[i].annotations.trafficLights)
    if (t.laneConnector == laneIdOf(roadblock, 1, 0)) return t.status;
  return std::nullopt;
}

double speed(const data::AgentBox& a) { return std::hypot(a.vx, a.vy); }

}  // namespace

// Hand-computed phases: green route 10 s, yellow 3 s, all red 2 s, cross green 8 s, yellow 3 s,
// all red 2 s: a 28 s cycle.
TEST(WorldEvents, SignalCycle) {
  Junction j;
  j.signalized = true;
  j.greenRoute = 10, j.greenCross = 8, j.signalOffset = 0;
  EXPECT_DOUBLE_EQ(j.cycle(), 28.0);
  EXPECT_EQ(j.signal(true, 0.0), TrafficLightStatus::kGreen);
  EXPECT_EQ(j.signal(false, 0.0), TrafficLightStatus::kRed);
  EXPECT_EQ(j.signal(true, 10.5), TrafficLightStatus::kYellow);
  EXPECT_EQ(j.signal(true, 13.5), TrafficLightStatus::kRed);
  EXPECT_EQ(j.signal(false, 13.5), TrafficLightStatus::kRed);  // all red
  EXPECT_EQ(j.signal(false, 15.5), TrafficLightStatus::kGreen);
  EXPECT_EQ(j.signal(false, 23.5), TrafficLightStatus::kYellow);
  EXPECT_EQ(j.signal(false, 26.5), TrafficLightStatus::kRed);
  EXPECT_EQ(j.signal(true, 26.5), TrafficLightStatus::kRed);
  EXPECT_EQ(j.signal(true, 28.5), TrafficLightStatus::kGreen);
  j.signalOffset = 5;  // the cycle started 5 s before t = 0
  EXPECT_EQ(j.signal(true, 5.5), TrafficLightStatus::kYellow);
  EXPECT_EQ(j.signal(true, -5.0), TrafficLightStatus::kGreen);
  j.signalized = false;
  EXPECT_EQ(j.signal(true, 0.0), TrafficLightStatus::kUnknown);
}

// The expert never passes a stop line while its light is red, stops at red in some logs, and,
// started at a red light, drives off once it turns green.
TEST(WorldEvents, ExpertObeysTrafficLights) {
  int stoppedAtRed = 0, restarted = 0, lightLogs = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    for (Scenario sc : {Scenario::kTrafficLight, Scenario::kRedLightStart}) {
      const auto s = sim20(sc, seed * 31 + 7);
      ASSERT_FALSE(s.net.junctions.empty());
      const auto& j = s.net.junctions.front();
      ASSERT_TRUE(j.signalized);
      ++lightLogs;
      bool sawRedStop = false;
      for (size_t i = 1; i < s.log.frames.size(); ++i) {
        const auto light = routeLight(s, i - 1, j.roadblock);
        const double before = egoFrontU(s, i - 1), after = egoFrontU(s, i);
        const double line = j.uEntry - 1.0;
        if (light && *light == TrafficLightStatus::kRed) {
          EXPECT_FALSE(before < line - 0.2 && after > line + 0.2)
              << scenarioName(sc) << " seed " << seed << " frame " << i << ": ran a red light";
        }
        if (light && *light == TrafficLightStatus::kRed && s.log.frames[i].ego.vx < 0.3 &&
            after < line + 0.2 && after > line - 30.0)
          sawRedStop = true;
      }
      stoppedAtRed += sawRedStop;
      if (sc == Scenario::kRedLightStart) {
        EXPECT_LT(s.log.frames.front().ego.vx, 0.01) << "seed " << seed;
        EXPECT_EQ(routeLight(s, 0, j.roadblock), TrafficLightStatus::kRed) << "seed " << seed;
        double vMax = 0;
        for (const auto& f : s.log.frames) vMax = std::max(vMax, f.ego.vx);
        restarted += vMax > 3.0;
      }
    }
  }
  EXPECT_EQ(lightLogs, 16);
  EXPECT_GE(stoppedAtRed, 8);  // every red_light_start log, and some traffic_light ones
  EXPECT_EQ(restarted, 8);
}

// Unprotected crossings: cross traffic drives through the junction while the expert, before its
// stop line, brakes or stands for it.
TEST(WorldEvents, ExpertWaitsForAGap) {
  int waitedWhileCrossing = 0;
  for (int seed = 1; seed <= 12; ++seed) {
    const auto s = sim20(Scenario::kUnprotectedCross, logSeed(101, seed));
    const auto& j = s.net.junctions.front();
    ASSERT_FALSE(j.signalized);
    bool waited = false;
    for (size_t i = 0; i < s.log.frames.size(); ++i) {
      const auto& f = s.log.frames[i];
      // Before its stop line, braking or standing (it slows early and often never has to stop).
      if (!(f.ego.vx < 0.5 || f.ego.ax < -0.5) || egoFrontU(s, i) > j.uEntry - 1.0) continue;
      if (j.uEntry - egoFrontU(s, i) > 30.0) continue;
      for (const auto& a : f.annotations.agents) {
        const Eigen::Vector2d local = Pose2(j.center.x(), j.center.y(), j.heading).applyInverse(a.pose.position());
        if (a.type == data::AgentType::kVehicle && speed(a) > 2.0 && std::abs(local.x()) < j.halfSize &&
            std::abs(local.y()) < j.halfSize)
          waited = true;
      }
    }
    waitedWhileCrossing += waited;
  }
  EXPECT_GE(waitedWhileCrossing, 4);
}

// A lead brakes hard to a standstill, a cutter moves into the ego's lane, a queued car moves
// off and the stopped expert follows.
TEST(WorldEvents, LeadBrakesCutInsAndRestarts) {
  int hardStops = 0, cutIns = 0, restarts = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    {
      const auto s = sim20(Scenario::kLeadBrake, seed * 13);
      // Some vehicle ahead of the ego loses >= 4 m/s within one 0.5 s frame... or stops from speed.
      std::map<std::string, double> prev;
      bool stop = false;
      for (const auto& f : s.log.frames)
        for (const auto& a : f.annotations.agents) {
          if (a.type != data::AgentType::kVehicle) continue;
          const auto it = prev.find(a.track);
          if (it != prev.end() && it->second - speed(a) > 1.4) stop = true;  // > 2.8 m/s^2
          prev[a.track] = speed(a);
        }
      hardStops += stop;
    }
    {
      const auto s = sim20(Scenario::kCutIn, seed * 17);
      // A vehicle that was beside the ego's lane ends up in it, ahead of the ego.
      std::map<std::string, int> side;
      bool cut = false;
      for (const auto& f : s.log.frames) {
        const double egoLat = s.net.route.project(f.ego.pose.position()).second;
        const double egoU = s.net.route.project(f.ego.pose.position()).first;
        for (const auto& a : f.annotations.agents) {
          if (a.type != data::AgentType::kVehicle) continue;
          const auto pr = s.net.route.project(a.pose.position());
          if (pr.first < egoU || pr.first > egoU + 40 || std::abs(pr.second) > 2 * s.net.halfWidth()) continue;
          const double rel = pr.second - egoLat;
          if (std::abs(rel) > 0.75 * s.net.laneWidth && std::abs(rel) < 1.3 * s.net.laneWidth)
            side[a.track] = 1;
          if (std::abs(rel) < 0.4 && side.count(a.track)) cut = true;
        }
      }
      cutIns += cut;
    }
    {
      const auto s = sim20(Scenario::kRedLightStart, seed * 19);
      // Started at rest: it moves off (above 2 m/s at some frame). Not "moving at the end": a log has
      // several events, and an ego that restarted may stop again for the next light or a lead.
      double vMax = 0.0;
      for (const auto& f : s.log.frames) vMax = std::max(vMax, f.ego.vx);
      restarts += s.log.frames.front().ego.vx < 0.01 && vMax > 2.0;
    }
  }
  EXPECT_GE(hardStops, 5);
  EXPECT_GE(cutIns, 4);
  EXPECT_GE(restarts, 6);
}

// On a one-lane road the expert passes a broken-down car through the oncoming lane and returns.
TEST(WorldEvents, OvertakesOnOneLaneRoads) {
  int passed = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const auto s = sim20(Scenario::kOvertake, seed * 23);
    ASSERT_EQ(s.net.lanes, 1);
    std::optional<double> parkedU;
    for (const auto& a : s.log.frames.front().annotations.agents)
      if (a.type == data::AgentType::kVehicle && speed(a) < 0.01) {
        const auto pr = s.net.route.project(a.pose.position());
        if (pr.second < 0 && pr.first > 40 && (!parkedU || pr.first < *parkedU)) parkedU = pr.first;
      }
    ASSERT_TRUE(parkedU.has_value());
    const auto& last = s.log.frames.back();
    const auto pr = s.net.route.project(last.ego.pose.position());
    if (pr.first > *parkedU + 8.0 && pr.second < 0) ++passed;  // beyond it and back in its lane
  }
  EXPECT_GE(passed, 3);
}

// No two road users overlap in any frame, and the expert touches nobody, over every scenario
// type (the turn_right bug: an oncoming left-turner and the ego met inside the junction).
TEST(WorldEvents, NoAgentAgentCollisions) {
  int logs = 0;
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    const Scenario sc = static_cast<Scenario>(seed % kNumScenarios);
    const auto s = sim20(sc, seed * 7717 + 3);
    ++logs;
    for (size_t fi = 0; fi < s.log.frames.size(); ++fi) {
      const auto& f = s.log.frames[fi];
      const auto& ag = f.annotations.agents;
      const Pose2 ego = EgoVehicle::center(f.ego.pose);
      for (size_t i = 0; i < ag.size(); ++i) {
        EXPECT_FALSE(boxesOverlap(ego, EgoVehicle::kLength, EgoVehicle::kWidth, ag[i].pose, ag[i].length,
                                  ag[i].width))
            << scenarioName(sc) << " seed " << seed << " frame " << fi << " ego hits " << ag[i].track;
        if (ag[i].type == data::AgentType::kTrafficCone) continue;
        for (size_t k = i + 1; k < ag.size(); ++k) {
          if (ag[k].type == data::AgentType::kTrafficCone) continue;
          // 0.1 m of slack: a queue stands 2 m apart; touching boxes of a parked row are fine.
          EXPECT_FALSE(boxesOverlap(ag[i].pose, ag[i].length - 0.2, ag[i].width - 0.2, ag[k].pose,
                                    ag[k].length - 0.2, ag[k].width - 0.2))
              << scenarioName(sc) << " seed " << seed << " frame " << fi << ": " << ag[i].track << " meets "
              << ag[k].track;
        }
      }
    }
  }
  EXPECT_EQ(logs, 30);
}

// Pedestrians: in some logs one crosses in front of the expert, in some one waits at the kerb
// while the expert passes, and the expert never touches one.
TEST(WorldEvents, PedestriansCrossOrWait) {
  int crossedAhead = 0, waited = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const auto s = sim20(Scenario::kPedestrian, logSeed(29, static_cast<int>(seed)));
    bool cross = false, wait = false;
    for (const auto& f : s.log.frames) {
      const double egoU = s.net.route.project(f.ego.pose.position()).first;
      for (const auto& a : f.annotations.agents) {
        if (a.type != data::AgentType::kPedestrian) continue;
        const auto pr = s.net.route.project(a.pose.position());
        if (pr.first < egoU || pr.first > egoU + 40) continue;
        if (std::abs(pr.second) < s.net.halfWidth() && speed(a) > 0.5) cross = true;
      }
      // The ego drives past one who still stands at the kerb of the zebra.
      for (const auto& a : f.annotations.agents) {
        if (a.type != data::AgentType::kPedestrian || speed(a) > 0.01) continue;
        const auto pr = s.net.route.project(a.pose.position());
        const double lat = std::abs(pr.second);
        if (lat > s.net.kerbOffset() && lat < s.net.kerbOffset() + 0.6 && f.ego.vx > 2.0 &&
            std::abs(egoU + EgoVehicle::kFrontLength - pr.first) < 3.0)
          wait = true;
      }
    }
    crossedAhead += cross;
    waited += wait;
  }
  EXPECT_GE(crossedAhead, 4);
  EXPECT_GE(waited, 2);
}

// Several events per log: a default-road log may hold a later junction (signalised or not) and a
// second crossing pedestrian.
TEST(WorldEvents, SeveralEventsPerLog) {
  int withLaterJunction = 0, withLights = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const auto s = sim20(Scenario::kFollow, seed * 37);
    withLaterJunction += !s.net.junctions.empty();
    for (const auto& j : s.net.junctions) withLights += j.signalized;
  }
  EXPECT_GE(withLaterJunction, 4);
  EXPECT_GE(withLights, 1);
}

// Traffic lights survive the log JSON; a version-1 log (no lights) still loads.
TEST(WorldEvents, TrafficLightsRoundTrip) {
  WorldParams p;
  p.duration = 8;
  auto s = simulateLog(p, Scenario::kRedLightStart, 5, "log_tl");
  const auto cams = presetCameras(data::sensorPreset("tiny"));
  for (size_t c = 0; c < data::kNumCameras; ++c) s.log.cameras[c] = calibrationOf(cams[c], "transfuser_crop");
  ASSERT_FALSE(s.log.frames.front().annotations.trafficLights.empty());
  const auto j = data::logToJson(s.log);
  EXPECT_EQ(j["version"].get<int>(), data::kDatasetVersion);
  const data::Log back = data::logFromJson(j, "log.json");
  ASSERT_EQ(back.frames.size(), s.log.frames.size());
  for (size_t i = 0; i < back.frames.size(); ++i) {
    const auto& a = s.log.frames[i].annotations.trafficLights;
    const auto& b = back.frames[i].annotations.trafficLights;
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].laneConnector, b[k].laneConnector);
      EXPECT_EQ(a[k].status, b[k].status);
    }
  }
  // Version 1: no traffic_lights field anywhere.
  auto old = j;
  old["version"] = 1;
  for (auto& f : old["frames"]) f["annotations"].erase("traffic_lights");
  const data::Log v1 = data::logFromJson(old, "old/log.json");
  for (const auto& f : v1.frames) EXPECT_TRUE(f.annotations.trafficLights.empty());
  // A bad status names the field.
  auto bad = j;
  bad["frames"][0]["annotations"]["traffic_lights"][0]["status"] = "purple";
  try {
    data::logFromJson(bad, "bad/log.json");
    FAIL() << "accepted status 'purple'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad/log.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("status"), std::string::npos) << e.what();
  }
}
