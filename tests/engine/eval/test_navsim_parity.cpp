// NAVSIM v1.1 as its code behaves (issue 18): the velocity-fit matrix, first-seen tracks, the 5 m
// PDM-Closed progress threshold, the unsimulated PDM-Closed reference, route correction, nuPlan's
// unclipped relative angle and the earliest at-fault collision. Expected numbers come from
// tests/engine/eval/navsim_reference.py (NumPy, NAVSIM's formulas) or are worked out in comments.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/data/scene.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/simulator.hpp"
#include "engine/eval/trajectory.hpp"
#include "scene_fixtures.hpp"

using namespace td::engine;
using namespace td::engine::eval;
using namespace td::engine::eval::test;

namespace {

// 10 m/s braking at 2.5 m/s^2 to a stop at 4 s: x(t) = 10 t - 1.25 t^2 (navsim_reference.py).
std::vector<Pose2> brakingPoses() {
  return alongX([](double t) { return 10.0 * t - 1.25 * t * t; });
}

// navsim_reference.py "NAVSIM velocity fit": pinv(A^T A + 1e-4 R^T R) A^T y with R built by
// _make_banded_difference_matrix as the code leaves it.
const double kNavsimVelocity[40] = {
    9.36475341548318,  9.35450683096605,  9.32376707741502,  9.24179440127922,  9.02661612642252,
    8.46305397798822,  8.23754580754233,  8.12458344463874,  8.01120452637382,  7.78403013448289,
    7.21588587707471,  6.98862749674142,  6.87499661314946,  6.76136234270691,  6.53409041497133,
    5.9659089022069,   5.73863629164936,  5.6249999727411,   5.51136362657389,  5.28409090698053,
    4.71590909436769,  4.48863637612243,  4.37500003399956,  4.26136372587611,  4.03409114362874,
    3.46590970501008,  3.23863797140145,  3.12500420919415,  3.01137465618097,  2.78411975934868,
    2.21598462186498,  1.98883410624623,  1.87551769687363,  1.76271898437451,  1.53763925624984,
    0.975198784374982, 0.762957096875009, 0.688672506250052, 0.646224168750056, 0.614387915625098};
// navsim_reference.py "intended jerk penalty": the banded matrix its docstring describes.
const double kIntendedVelocity[40] = {
    9.40206555136742,  9.41332521224739,  9.39751932176004,  9.28925711629073,  9.00062851046471,
    8.5294663026166,   8.24797478061637,  8.12389192971735,  8.00198095455638,  7.72811313005285,
    7.27117877656987,  6.99695508441759,  6.87504046733621,  6.75307825464838,  6.47867130834058,
    6.02134423575083,  5.74695033587651,  5.62499867196417,  5.50304797138387,  5.22865828954136,
    4.77134171045859,  4.49695202861609,  4.37500132803578,  4.25304966412346,  3.97865576424913,
    3.52132869165938,  3.24692174535159,  3.12495953266378,  3.00304491558238,  2.72882122343008,
    2.27188686994712,  1.99801904544362,  1.87610807028261,  1.75202521938356,  1.47053369738334,
    0.999371489535262, 0.710742883709276, 0.602480678239969, 0.586674787752663, 0.597934448632675};

std::vector<Eigen::Vector2d> rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

data::Lane lane(int id, int roadblock, double x0, double x1, std::vector<int> succ,
                bool connector = false) {
  data::Lane l;
  l.id = id;
  l.roadblock = roadblock;
  l.connector = connector;
  l.centerline = {{x0, 0.0}, {0.5 * (x0 + x1), 0.0}, {x1, 0.0}};
  l.polygon = rect(x0, -1.75, x1, 1.75);
  l.successors = std::move(succ);
  return l;
}

// Roadblocks 1 (x 0..50), 2 (50..100), 3 (100..150) in a row, one lane each.
data::MapAnnotations chain() {
  data::MapAnnotations m;
  m.lanes.push_back(lane(10, 1, 0, 50, {20}));
  m.lanes.push_back(lane(20, 2, 50, 100, {30}));
  m.lanes.push_back(lane(30, 3, 100, 150, {}));
  m.drivable = {{1, false, rect(0, -1.75, 50, 1.75)},
                {2, false, rect(50, -1.75, 100, 1.75)},
                {3, false, rect(100, -1.75, 150, 1.75)}};
  return m;
}

ScoringContext contextOf(const PdmObservation& obs, const Polyline& centreline,
                         const DrivableIndex& map) {
  ScoringContext ctx;
  ctx.observation = &obs;
  ctx.centreline = &centreline;
  ctx.map = &map;
  return ctx;
}

}  // namespace

// Item 1: the braking trajectory's reference velocity is NAVSIM's acceleration-size fit.
TEST(NavsimParity, BrakingVelocityFitUsesNavsimsBandedMatrix) {
  EgoInitialState ego;
  ego.vx = 10.0;
  const std::vector<Pose2> ref = referencePoses(ego, brakingPoses());
  const ReferenceProfiles navsim = fitReferenceProfiles(ref);
  ASSERT_EQ(navsim.velocity.size(), 40u);
  for (int i = 0; i < 40; ++i) EXPECT_NEAR(navsim.velocity[i], kNavsimVelocity[i], 1e-9) << i;
  LqrParams intended;
  intended.intendedJerkPenalty = true;
  const ReferenceProfiles jerk = fitReferenceProfiles(ref, intended);
  for (int i = 0; i < 40; ++i) EXPECT_NEAR(jerk.velocity[i], kIntendedVelocity[i], 1e-9) << i;
  // The two fits give different simulated trajectories (the default is NAVSIM's).
  const EgoState init = initialEgoState(ego);
  const auto a = simulate(ref, init), b = simulate(ref, init, intended);
  double maxDx = 0.0;
  for (int t = 0; t < 41; ++t) maxDx = std::max(maxDx, std::abs(a[t].x - b[t].x));
  EXPECT_GT(maxDx, 1e-3);
  EXPECT_EQ(simulate(ref, init)[40].x, a[40].x);
}

// Item 2: a track first seen at rest is a stopped track for is_track_stopped even when it later
// drives into the ego from behind, and keeps its first box size.
TEST(NavsimParity, TrackStartingAtRestIsAStoppedTrack) {
  PdmScene s = straightRoad(5.0);
  PdmTrack t;
  t.id = "starter";
  t.type = ObjectType::Vehicle;
  // Frames at 0, 0.5, 1.0, 1.5 s: x = -10, -8, -2, 6, speeds 0, 4, 12, 16 m/s; length 4.5 at the
  // first frame, 6.0 afterwards (NAVSIM keeps 4.5 throughout).
  const double xs[4] = {-10, -8, -2, 6}, vs[4] = {0, 4, 12, 16};
  for (int f = 0; f < 4; ++f)
    t.frames[f] = BoxState{xs[f], 0.0, 0.0, f == 0 ? 4.5 : 6.0, 2.0, vs[f], 0.0};
  s.tracks.push_back(t);
  const MetricCache c = buildMetricCache(s);
  ASSERT_EQ(c.observation.tracks.size(), 1u);
  EXPECT_EQ(c.observation.tracks[0].speed, 0.0);  // first-seen, not 16 m/s
  // Step 12 (t = 1.2): x = -2 + 0.4 * 8 = 1.2, length 4.5 -> corners at x = 1.2 +- 2.25.
  const ObservedObject& o = c.observation.steps[12][0];
  EXPECT_NEAR(o.corners[0].x(), 3.45, 1e-12);
  EXPECT_NEAR(o.corners[1].x(), -1.05, 1e-12);
  // Ego at 5 m/s: its rear bumper is at 5 t - 1.127, the car's front at -2 + 16 (t - 1) + 2.25, so
  // they first overlap at t = 14.623 / 11 = 1.329 s -> step 14. The car is behind the ego (angle
  // pi), which with a moving car would be a rear collision, not at fault; first seen at rest it is
  // a stopped track: at fault, NC = 0.
  const PdmResult r = scoreTrajectory(c, alongX([](double t) { return 5.0 * t; }));
  EXPECT_EQ(r.noAtFaultCollision, 0.0);
  ASSERT_TRUE(r.atFaultCollision);
  EXPECT_EQ(r.atFaultCollision->collisionType, CollisionType::StoppedTrack);
  EXPECT_EQ(r.atFaultCollision->step, 14);
  EXPECT_EQ(r.score, 0.0);
}

// Item 3: every PDM-Closed proposal stays under 5 m (lane speed limit 1 m/s from rest), so with
// v1.1's threshold every EP is 1, every on-lane proposal scores (5 + 5 + 2) / 12 = 1 and argmax
// keeps the first: the 0.2 fraction on the centreline. (With v1.0's 0.1 m the fastest, proposal 4,
// would win.) Standing still then scores 1: both raw progresses are under 5 m.
TEST(NavsimParity, PdmClosedWithAllProposalsUnderFiveMetres) {
  PdmScene s = straightRoad(0.0);
  for (PdmLane& l : s.map.lanes) l.speedLimit = 1.0;
  const MetricCache c = buildMetricCache(s);
  ASSERT_EQ(c.pdmClosed.proposalScores.size(), 15u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(c.pdmClosed.proposalScores[i], 1.0) << i;
  EXPECT_EQ(c.pdmClosed.bestProposal, 0);
  EXPECT_LT(c.pdmMetrics.rawProgress, 5.0);
  const PdmResult r = scoreTrajectory(c, alongX([](double) { return 0.0; }));
  EXPECT_EQ(r.egoProgress, 1.0);
  EXPECT_EQ(r.score, 1.0);
}

// Item 4: the cache holds the best proposal's unsimulated IDM poses; the EP reference simulates
// them once. Free road from 10 m/s towards the 15 m/s limit (fraction 1.0 on the centreline,
// proposal 4): progress s += v dt, v += 1.5 (1 - (v / 15)^4) dt.
TEST(NavsimParity, PdmClosedReferenceIsTheUnsimulatedIdmUnroll) {
  const MetricCache c = buildMetricCache(straightRoad(10.0));
  EXPECT_EQ(c.pdmClosed.bestProposal, 4);
  ASSERT_EQ(c.pdmClosed.reference.size(), 41u);
  double prog = 0.0, v = 10.0;
  for (int t = 0; t < 41; ++t) {
    EXPECT_NEAR(c.pdmClosed.reference[t].x, prog, 1e-9) << t;
    EXPECT_NEAR(c.pdmClosed.reference[t].y, 0.0, 1e-12);
    const double a = 1.5 * (1.0 - std::pow(v / 15.0, 4.0));
    prog += v * kSimDt;
    v += a * kSimDt;
  }
  const std::vector<EgoState> once = simulate(c.pdmClosed.reference, c.initialState);
  for (int t = 0; t < 41; ++t) EXPECT_EQ(c.pdmStates[t].x, once[t].x);
  const PdmResult r = scoreTrajectory(c, alongX([](double t) { return 10.0 * t; }));
  ScoringContext ctx = contextOf(c.observation, c.centreline, c.map);
  EXPECT_DOUBLE_EQ(r.pdmRawProgress, scoreProposal(once, ctx).rawProgress);
}

// Item 5: route_roadblock_correction fills a gap, prepends the ego's roadblock, drops repeats and
// unknown ids, and cuts a loop of overlapping roadblock connectors.
TEST(NavsimParity, RouteCorrection) {
  const data::MapAnnotations m = chain();
  const Pose2 inFirst(10.0, 0.0, 0.0), inSecond(60.0, 0.0, 0.0);
  // Gap: 1 and 3 are not linked; BFS 1 -> 2 -> 3 inserts 2.
  EXPECT_EQ(correctRoute(m, {1, 3}, inFirst), (std::vector<int>{1, 2, 3}));
  // Off-route start in roadblock 1: backward BFS from 2 reaches 1 at depth 2, path [1, 2].
  EXPECT_EQ(correctRoute(m, {2, 3}, inFirst), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(correctRoute(m, {1, 1, 2, 99, 3}, inFirst), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(correctRoute(m, {2, 3}, inSecond), (std::vector<int>{2, 3}));
  // The centreline of the corrected route runs to x = 150; the raw one stops in roadblock 1.
  EXPECT_NEAR(Polyline(routeCentreline(m, correctRoute(m, {1, 3}, inFirst), inFirst)).length(),
              150.0, 1e-9);
  EXPECT_NEAR(Polyline(routeCentreline(m, {1, 3}, inFirst)).length(), 50.0, 1e-9);

  // Loop: roadblock connectors 4 (x 50..60) and 6 (x 55..65) overlap by 5 x 3.5 = 17.5 m^2.
  data::MapAnnotations loop;
  loop.lanes.push_back(lane(10, 1, 0, 50, {40}));
  loop.lanes.push_back(lane(40, 4, 50, 60, {50}, true));
  loop.lanes.push_back(lane(50, 5, 60, 70, {60}));
  loop.lanes.push_back(lane(60, 6, 55, 65, {}, true));
  EXPECT_EQ(correctRoute(loop, {1, 4, 5, 6}, inFirst), (std::vector<int>{1, 4, 5}));
  // 0.1 x 3.5 = 0.35 m^2 of overlap is not a loop (NAVSIM: area > 1).
  loop.lanes[3] = lane(60, 6, 59.9, 65, {}, true);
  EXPECT_EQ(correctRoute(loop, {1, 4, 5, 6}, inFirst), (std::vector<int>{1, 4, 5, 6}));
}

TEST(NavsimParity, IntersectionAreaOfPolygons) {
  const Polygon a = {{0, 0}, {4, 0}, {4, 2}, {0, 2}};
  EXPECT_NEAR(intersectionArea(a, {{1, 1}, {5, 1}, {5, 3}, {1, 3}}), 3.0, 1e-12);
  EXPECT_NEAR(intersectionArea(a, {{4, 0}, {6, 0}, {6, 2}, {4, 2}}), 0.0, 1e-12);  // shared edge
  EXPECT_NEAR(intersectionArea(a, {{1, 0.5}, {2, 0.5}, {2, 1.5}, {1, 1.5}}), 1.0, 1e-12);  // inside
  EXPECT_NEAR(intersectionArea(a, a), 8.0, 1e-12);
  // Clockwise input and a concave L: {x<2 or y<1} within [0,4]x[0,2] overlaps [1,3]x[0,2] by 3.
  const Polygon l = {{0, 0}, {0, 2}, {2, 2}, {2, 1}, {4, 1}, {4, 0}};
  EXPECT_NEAR(intersectionArea(l, {{1, 0}, {3, 0}, {3, 2}, {1, 2}}), 3.0, 1e-12);
}

// Item 6: nuPlan's arccos without clipping: 0/0 and a dot product of 1 + ulp are NaN (neither
// ahead nor behind). navsim_reference.py: (3, 4) to itself -> nan; heading 0.2 towards the point
// 1.5 m along it -> dot 1.0000000000000002 -> nan; heading 0 towards (2, 0) -> 0.
TEST(NavsimParity, RelativeAngleIsNanOnTheHeadingLineEdgeCases) {
  EgoState e;
  e.x = 3.0, e.y = 4.0, e.heading = 0.3;
  EXPECT_TRUE(std::isnan(agentRelativeAngle(e, Vec2(3.0, 4.0))));
  EgoState d;
  d.heading = 0.2;
  EXPECT_TRUE(std::isnan(agentRelativeAngle(d, Vec2(1.5 * std::cos(0.2), 1.5 * std::sin(0.2)))));
  EgoState z;
  EXPECT_EQ(agentRelativeAngle(z, Vec2(2.0, 0.0)), 0.0);
}

// Item 6 in the scorer: a pedestrian riding exactly on the ego's rear axle at every step. At step 0
// its distance is 0, the angle NaN: not ahead and (single lane, on road, no intersection) TTC puts
// it on the ignore list, so TTC stays 1 (a clipped angle of 0 would call it ahead and fire). The
// collision itself is lateral (the front bumper is 4 m away) and not at fault: NC = 1.
TEST(NavsimParity, ObjectOnTheEgoRearAxleIsNeitherAheadNorBehind) {
  const PdmScene s = straightRoad(5.0);
  const DrivableIndex map(s.map);
  const Polyline centreline(s.map.routeCentreline);
  std::vector<EgoState> states(41);
  for (int t = 0; t < 41; ++t) states[t].x = 0.5 * t, states[t].vx = 5.0;
  PdmObservation obs;
  obs.tracks.push_back({"walker", ObjectType::Pedestrian, 5.0});
  obs.steps.resize(51);
  for (int t = 0; t < 51; ++t) {
    ObservedObject o;
    o.track = 0;
    o.centre = Vec2(0.5 * t, 0.0);
    o.corners = boxCorners(0.5 * t, 0.0, 0.0, 0.5, 0.5);
    o.velocity = Vec2(5.0, 0.0);
    o.box = Aabb::of(o.corners);
    obs.steps[t].push_back(o);
  }
  const ProposalMetrics m = scoreProposal(states, contextOf(obs, centreline, map));
  EXPECT_EQ(m.timeToCollision, 1.0);
  EXPECT_FALSE(m.ttcInfraction);
  EXPECT_EQ(m.noAtFaultCollision, 1.0);
}

// Item 7: NC is the minimum over at-fault collisions, the reported one the earliest. A cone at
// x = 12 (rear at 11.75) is hit at step 8 (4.049 + 10 t >= 11.75 at t = 0.770), the parked car at
// x = 25 at step 19: NC = 0 (the car), reported collision = the cone at step 8.
TEST(NavsimParity, EarliestAtFaultCollisionIsReported) {
  PdmScene s = straightRoad(10.0);
  s.tracks.push_back(
      movingTrack("cone", ObjectType::TrafficCone, 12.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0));
  s.tracks.push_back(
      movingTrack("parked", ObjectType::Vehicle, 25.0, 0.0, 0.0, 4.6, 2.0, 0.0, 0.0));
  const PdmResult r =
      scoreTrajectory(buildMetricCache(s), alongX([](double t) { return 10.0 * t; }));
  EXPECT_EQ(r.noAtFaultCollision, 0.0);
  ASSERT_TRUE(r.atFaultCollision);
  EXPECT_EQ(r.atFaultCollision->trackId, "cone");
  EXPECT_EQ(r.atFaultCollision->step, 8);
}

TEST(NavsimParity, CacheOfAnotherVersionIsRefused) {
  MetricCache c = buildMetricCache(straightRoad(10.0));
  c.version = kMetricCacheVersion - 1;
  EXPECT_THROW(scoreTrajectory(c, alongX([](double t) { return 10.0 * t; })), Error);
}
