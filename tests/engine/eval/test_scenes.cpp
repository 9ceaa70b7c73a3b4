// Hand-built scenes, one per PDM rule (reference §1): NC, DAC, TTC, EP, comfort, PDMS.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/eval/pdm_score.hpp"
#include "scene_fixtures.hpp"

using namespace td::engine;
using namespace td::engine::eval;
using namespace td::engine::eval::test;

namespace {
std::vector<Pose2> cruise(double v) {
  return alongX([v](double t) { return v * t; });
}
}  // namespace

TEST(EvalScenes, OpenRoadCruiseScoresOne) {
  const MetricCache c = buildMetricCache(straightRoad(10.0));
  const PdmResult r = scoreTrajectory(c, cruise(10.0));
  EXPECT_EQ(r.noAtFaultCollision, 1.0);
  EXPECT_EQ(r.drivableAreaCompliance, 1.0);
  EXPECT_EQ(r.timeToCollision, 1.0);
  EXPECT_EQ(r.comfort, 1.0);
  ASSERT_EQ(r.states.size(), 41u);
  EXPECT_NEAR(r.rawProgress, 40.0, 0.5);
  // PDM-Closed (IDM towards 15 m/s from 10 m/s) goes further than 40 m: EP = 40 / its progress.
  EXPECT_GT(r.pdmRawProgress, 40.0);
  EXPECT_NEAR(r.egoProgress, r.rawProgress / r.pdmRawProgress, 1e-12);
  EXPECT_NEAR(r.score, (5.0 + 5.0 * r.egoProgress + 2.0) / 12.0, 1e-12);
}

TEST(EvalScenes, DrivingIntoAStoppedCarIsNcZero) {
  PdmScene s = straightRoad(10.0);
  s.tracks.push_back(
      movingTrack("parked", ObjectType::Vehicle, 25.0, 0.0, 0.0, 4.6, 2.0, 0.0, 0.0));
  const PdmResult r = scoreTrajectory(buildMetricCache(s), cruise(10.0));
  EXPECT_EQ(r.noAtFaultCollision, 0.0);
  EXPECT_EQ(r.score, 0.0);
  ASSERT_TRUE(r.atFaultCollision);
  EXPECT_EQ(r.atFaultCollision->trackId, "parked");
  EXPECT_EQ(r.atFaultCollision->objectType, ObjectType::Vehicle);
  EXPECT_EQ(r.atFaultCollision->collisionType, CollisionType::StoppedTrack);
  // Front bumper at 4.049 + 10 t meets the car's rear at 25 - 2.3 = 22.7 m: t = 1.865 s -> step 19.
  EXPECT_EQ(r.atFaultCollision->step, 19);
  EXPECT_NEAR(r.atFaultCollision->time, 1.9, 1e-12);
}

TEST(EvalScenes, DrivingIntoAConeIsNcHalf) {
  PdmScene s = straightRoad(10.0);
  s.tracks.push_back(
      movingTrack("cone", ObjectType::TrafficCone, 25.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0));
  const PdmResult r = scoreTrajectory(buildMetricCache(s), cruise(10.0));
  EXPECT_EQ(r.noAtFaultCollision, 0.5);
  ASSERT_TRUE(r.atFaultCollision);
  EXPECT_EQ(r.atFaultCollision->objectType, ObjectType::TrafficCone);
  // Multiplier 0.5; TTC already fired on the cone ahead.
  EXPECT_EQ(r.timeToCollision, 0.0);
  EXPECT_NEAR(r.score, 0.5 * (5.0 * 0.0 + 5.0 * r.egoProgress + 2.0 * r.comfort) / 12.0, 1e-12);
}

TEST(EvalScenes, RearEndedWhileStoppedIsNotAtFault) {
  PdmScene s = straightRoad(0.0);
  // A car 15 m behind at 8 m/s runs into the standing ego.
  s.tracks.push_back(
      movingTrack("tailgater", ObjectType::Vehicle, -15.0, 0.0, 0.0, 4.6, 2.0, 8.0, 0.0));
  const PdmResult r = scoreTrajectory(buildMetricCache(s), alongX([](double) { return 0.0; }));
  EXPECT_EQ(r.noAtFaultCollision, 1.0);
  EXPECT_FALSE(r.atFaultCollision);
  EXPECT_EQ(r.timeToCollision, 1.0);  // TTC skips a standing ego
}

TEST(EvalScenes, LeavingTheRoadIsDacZero) {
  PdmScene s = straightRoad(10.0);
  std::vector<Pose2> poses;
  for (int k = 1; k <= 8; ++k)
    poses.emplace_back(5.0 * k, 0.5 * k * k, std::atan(k / 5.0));  // veers left off
  const PdmResult r = scoreTrajectory(buildMetricCache(s), poses);
  EXPECT_EQ(r.drivableAreaCompliance, 0.0);
  EXPECT_EQ(r.score, 0.0);
  EXPECT_EQ(r.egoProgress, 0.0);  // raw * NC * DAC = 0 against PDM-Closed's > 5 m
}

TEST(EvalScenes, ZigZagIsUncomfortable) {
  PdmScene s = straightRoad(10.0);
  s.map.drivable[0].polygon = {Vec2(-100, -20), Vec2(300, -20), Vec2(300, 20),
                               Vec2(-100, 20)};  // room to swerve
  std::vector<Pose2> poses;
  for (int k = 1; k <= 8; ++k)
    poses.emplace_back(5.0 * k, (k % 2 ? 1.5 : -1.5), (k % 2 ? 0.5 : -0.5));
  const PdmResult r = scoreTrajectory(buildMetricCache(s), poses);
  EXPECT_EQ(r.comfort, 0.0);
  EXPECT_FALSE(r.comfortChecks[kYawAccel]);
}

TEST(EvalScenes, StandingStillOnAnOpenRoadIsEpZero) {
  const MetricCache c = buildMetricCache(straightRoad(0.0));
  const PdmResult r = scoreTrajectory(c, alongX([](double) { return 0.0; }));
  EXPECT_GT(r.pdmRawProgress, 5.0);  // IDM from rest, a_max 1.5 m/s^2
  EXPECT_EQ(r.rawProgress, 0.0);
  EXPECT_EQ(r.egoProgress, 0.0);
  EXPECT_EQ(r.noAtFaultCollision, 1.0);
  EXPECT_EQ(r.timeToCollision, 1.0);
  EXPECT_EQ(r.comfort, 1.0);
  EXPECT_NEAR(r.score, 7.0 / 12.0, 1e-12);  // (5 TTC + 0 EP + 2 C) / 12
}

TEST(EvalScenes, NearMissAheadIsTtcZero) {
  // 10 m/s for 1.5 s, then braking at 6 m/s^2 to a stop after 15 + 8.33 m; the parked car's rear is
  // 1 m beyond the planned final front bumper. The tracked ego lags the plan (it ends ~0.5 m
  // further, still rolling at 0.6 m/s) without touching the car, but its 0.9 s constant-speed
  // projection reaches ~1.2 m beyond the planned stop.
  const double stop = 15.0 + 100.0 / 12.0;
  PdmScene s = straightRoad(10.0);
  s.tracks.push_back(movingTrack("parked", ObjectType::Vehicle, stop + kEgoFrontLength + 1.0 + 2.3,
                                 0.0, 0.0, 4.6, 2.0, 0.0, 0.0));
  const auto x = [](double t) {
    if (t <= 1.5) return 10.0 * t;
    const double u = std::min(t - 1.5, 10.0 / 6.0);
    return 15.0 + 10.0 * u - 3.0 * u * u;
  };
  const PdmResult r = scoreTrajectory(buildMetricCache(s), alongX(x));
  EXPECT_EQ(r.noAtFaultCollision, 1.0);
  EXPECT_EQ(r.timeToCollision, 0.0);
  ASSERT_TRUE(r.ttcInfraction);
  EXPECT_EQ(r.ttcInfraction->trackId, "parked");
}

TEST(EvalScenes, EpNormalisationAroundFiveMetres) {
  auto m = [](double raw, double nc) {
    ProposalMetrics p;
    p.rawProgress = raw;
    p.noAtFaultCollision = nc;
    return p;
  };
  // Both below 5 m: EP 1 (0 where NC * DAC = 0).
  auto ep = normalisedProgress({m(4.9, 1.0), m(3.0, 1.0)}, 5.0);
  EXPECT_EQ(ep[1], 1.0);
  ep = normalisedProgress({m(4.9, 1.0), m(3.0, 0.0)}, 5.0);
  EXPECT_EQ(ep[1], 0.0);
  ep = normalisedProgress({m(5.0, 1.0), m(2.0, 1.0)}, 5.0);  // exactly 5 is not above the threshold
  EXPECT_EQ(ep[1], 1.0);
  ep = normalisedProgress({m(10.0, 1.0), m(5.0, 1.0)}, 5.0);
  EXPECT_DOUBLE_EQ(ep[1], 0.5);
  ep = normalisedProgress({m(4.0, 1.0), m(6.0, 1.0)}, 5.0);  // the agent beats PDM-Closed
  EXPECT_DOUBLE_EQ(ep[1], 1.0);
  EXPECT_DOUBLE_EQ(ep[0], 4.0 / 6.0);
  ep = normalisedProgress({m(12.0, 0.5), m(4.0, 0.5)}, 5.0);  // NC 0.5 halves both raw values
  EXPECT_DOUBLE_EQ(ep[1], 1.0 / 3.0);
  ep = normalisedProgress({m(10.0, 0.5), m(4.0, 1.0)}, 5.0);  // 10 * 0.5 = 5 is not above 5 m
  EXPECT_EQ(ep[1], 1.0);
  ep = normalisedProgress({m(20.0, 0.0), m(4.0, 1.0)},
                          5.0);  // a colliding PDM-Closed does not count
  EXPECT_DOUBLE_EQ(ep[1], 1.0);
}

TEST(EvalScenes, ObservationInterpolatesTo10HzAndHoldsOneFrameTracks) {
  PdmTrack moving = movingTrack("m", ObjectType::Vehicle, 0.0, 0.0, 3.0, 4.0, 2.0, 2.0, 0.0);
  moving.frames[10].reset();  // last frame missing: no extrapolation after 4.5 s
  // Heading 3.0 -> -3.0 crosses pi: the short way is +0.283 rad per frame.
  moving.frames[1]->heading = -3.0;
  PdmTrack once;
  once.id = "o";
  once.type = ObjectType::Barrier;
  once.frames[4] = BoxState{7.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0};
  const PdmObservation obs = interpolateObservation({moving, once});
  ASSERT_EQ(obs.steps.size(), 51u);
  EXPECT_EQ(obs.steps[45].size(), 2u);
  EXPECT_EQ(obs.steps[46].size(), 1u);  // only the one-frame barrier, held over the whole horizon
  EXPECT_EQ(obs.steps[0].size(), 2u);
  const ObservedObject& a = obs.steps[3][0];
  EXPECT_NEAR(a.centre.x(), 0.6, 1e-12);  // 2 m/s * 0.3 s
  const double h = 3.0 + 0.6 * (2.0 * kPi - 6.0);
  const Vec2 front = 0.5 * (a.corners[0] + a.corners[3]) - a.centre;  // points along the heading
  EXPECT_NEAR(std::atan2(front.y(), front.x()), wrapAngle(h), 1e-9);
  EXPECT_NEAR(obs.steps[50][0].centre.x(), 7.0, 1e-12);
}

TEST(EvalScenes, InvalidSceneIsRejectedWithTheToken) {
  PdmScene s = straightRoad(10.0);
  s.token = "tok123";
  s.map.routeCentreline.clear();
  try {
    buildMetricCache(s);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tok123"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("centreline"), std::string::npos);
  }
}

TEST(EvalScenes, ConstantVelocityAndPdmClosedPlanners) {
  PdmScene s = straightRoad(8.0);
  s.ego.vy = 6.0;  // |v| = 10
  const auto cv = constantVelocityPoses(s.ego);
  ASSERT_EQ(cv.size(), 8u);
  EXPECT_DOUBLE_EQ(cv[7].x, 40.0);
  EXPECT_DOUBLE_EQ(cv[7].y, 0.0);
  // PDM-Closed scored as an agent on its own scene: no collision, on the road, full EP.
  const MetricCache c = buildMetricCache(straightRoad(10.0));
  const PdmResult r = scoreTrajectory(c, posesFromStates(c.ego, c.pdmClosed.states));
  EXPECT_EQ(r.noAtFaultCollision, 1.0);
  EXPECT_EQ(r.drivableAreaCompliance, 1.0);
  EXPECT_GT(r.egoProgress, 0.97);
}
