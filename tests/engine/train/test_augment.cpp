// Data scaling: identity at P = 0, re-anchoring at P = 1 against hand-computed poses, noise statistics.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/train/augment.hpp"

using namespace td::engine;
using train::EgoSample;

namespace {
// x(t) = t² + 10 t along the x axis (speed 2t + 10), sampled at -1.5 .. 4.0 s.
EgoSample accelerating() {
  EgoSample s;
  auto x = [](double t) { return t * t + 10 * t; };
  for (int i = 0; i < 4; ++i) s.history[size_t(i)] = Pose2(x(-1.5 + 0.5 * i), 0, 0);
  for (int i = 0; i < 8; ++i) {
    const double t = 0.5 * (i + 1);
    s.target[size_t(i)] = Pose2(x(t), 0, 0);
    s.targetSpeeds[size_t(i)] = 2 * t + 10;
  }
  s.status = {0, 1, 0, 0, 10.0f, 0.0f, 2.0f, 0.0f};
  return s;
}
}  // namespace

TEST(Augment, ProbabilityZeroIsTheIdentity) {
  const EgoSample s = accelerating();
  train::AugmentConfig cfg;  // both probabilities 0
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Rng rng(seed);
    train::AugmentInfo info;
    const EgoSample o = train::augment(s, cfg, rng, &info);
    EXPECT_FALSE(info.resampled || info.noised);
    for (int i = 0; i < 8; ++i) {
      EXPECT_EQ(o.target[size_t(i)].x, s.target[size_t(i)].x);
      EXPECT_EQ(o.target[size_t(i)].y, s.target[size_t(i)].y);
      EXPECT_EQ(o.target[size_t(i)].heading, s.target[size_t(i)].heading);
      EXPECT_EQ(o.targetSpeeds[size_t(i)], s.targetSpeeds[size_t(i)]);
    }
    for (int i = 0; i < 8; ++i) EXPECT_EQ(o.status[size_t(i)], s.status[size_t(i)]);
  }
}

TEST(Augment, ZeroJitterReanchorIsTheIdentity) {
  const EgoSample s = accelerating();
  const EgoSample o = train::reanchor(s, 0.0, 0.0, 0.0);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(o.target[size_t(i)].x, s.target[size_t(i)].x, 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(o.history[size_t(i)].x, s.history[size_t(i)].x, 1e-12);
}

TEST(Augment, ReanchorEarlierOnThePathResamplesTheFuture) {
  // tau0 = -0.25 s: anchor at the midpoint of the knots x(-0.5) = -4.75 and x(0) = 0, i.e. -2.375.
  const EgoSample o = train::reanchor(accelerating(), -0.25, 0.0, 0.0);
  // Pose 1 at t = 0.25: midpoint of x(0) = 0 and x(0.5) = 5.25 -> 2.625; relative: 2.625 + 2.375 = 5.0.
  EXPECT_NEAR(o.target[0].x, 5.0, 1e-12);
  // Pose 2 at t = 0.75: midpoint of 5.25 and x(1) = 11 -> 8.125; relative 10.5.
  EXPECT_NEAR(o.target[1].x, 10.5, 1e-12);
  // Pose 8 at t = 3.75: midpoint of x(3.5) = 47.25 and x(4) = 56 -> 51.625; relative 54.0.
  EXPECT_NEAR(o.target[7].x, 54.0, 1e-12);
  for (const auto& p : o.target) EXPECT_NEAR(p.y, 0.0, 1e-12);
  // Speed at 0.25 s: midway between the status speed 10 and v(0.5) = 11.
  EXPECT_NEAR(o.targetSpeeds[0], 10.5, 1e-12);
  EXPECT_NEAR(o.targetSpeeds[7], 0.5 * (17 + 18), 1e-12);
  // The new current pose is the anchor itself; history[0] at -1.75 is extrapolated on the first
  // segment: x(-1.5) = -12.75, x(-1) = -9, slope 7.5/s -> -14.625; relative -12.25.
  EXPECT_NEAR(o.history[3].x, 0.0, 1e-12);
  EXPECT_NEAR(o.history[0].x, -14.625 + 2.375, 1e-12);
}

TEST(Augment, LateralAndHeadingJitterReexpressPosesAndStatus) {
  const EgoSample s = accelerating();
  // 0.5 m to the left: every future pose is 0.5 m to the right of the new frame.
  const EgoSample l = train::reanchor(s, 0.0, 0.5, 0.0);
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(l.target[size_t(i)].x, s.target[size_t(i)].x, 1e-12);
    EXPECT_NEAR(l.target[size_t(i)].y, -0.5, 1e-12);
  }
  // Rotated by +0.1 rad: a point (x, 0) appears at (x cos 0.1, -x sin 0.1) with heading -0.1, and the
  // velocity (10, 0) becomes (10 cos 0.1, -10 sin 0.1).
  const EgoSample h = train::reanchor(s, 0.0, 0.0, 0.1);
  const double x = s.target[3].x;
  EXPECT_NEAR(h.target[3].x, x * std::cos(0.1), 1e-9);
  EXPECT_NEAR(h.target[3].y, -x * std::sin(0.1), 1e-9);
  EXPECT_NEAR(h.target[3].heading, -0.1, 1e-12);
  EXPECT_NEAR(h.status[4], 10 * std::cos(0.1), 1e-5);
  EXPECT_NEAR(h.status[5], -10 * std::sin(0.1), 1e-5);
  EXPECT_NEAR(h.status[6], 2 * std::cos(0.1), 1e-5);
}

TEST(Augment, ProbabilityOneMovesTheAnchor) {
  const EgoSample s = accelerating();
  train::AugmentConfig cfg;
  cfg.resampleProb = 1.0;
  int moved = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Rng rng(seed);
    train::AugmentInfo info;
    const EgoSample o = train::augment(s, cfg, rng, &info);
    ASSERT_TRUE(info.resampled);
    EXPECT_LE(info.timeShift, 0.0);
    EXPECT_GE(info.timeShift, -cfg.maxTimeShift);
    EXPECT_LE(std::abs(info.lateral), cfg.lateralJitter);
    EXPECT_LE(std::abs(info.heading), cfg.headingJitter);
    // The anchor sits on the path, offset sideways by `lateral`.
    EXPECT_NEAR(info.anchor.y, info.lateral, 1e-9);
    EXPECT_NEAR(info.anchor.heading, info.heading, 1e-12);
    // The future re-expressed in the anchor frame, compared with reanchor's.
    const EgoSample r = train::reanchor(s, info.timeShift, info.lateral, info.heading);
    for (int i = 0; i < 8; ++i) EXPECT_EQ(o.target[size_t(i)].x, r.target[size_t(i)].x);
    if (std::abs(o.target[7].x - s.target[7].x) > 1e-3 || std::abs(o.target[7].y) > 1e-3) ++moved;
  }
  EXPECT_EQ(moved, 100);
}

TEST(Augment, NoiseInjectionHitsTheRequestedFractionWithSigma) {
  const EgoSample s = accelerating();
  train::AugmentConfig cfg;
  cfg.noiseProb = 0.1;
  cfg.noiseSigma = 0.3;
  int noised = 0;
  double sum2 = 0;
  int n = 0;
  for (uint64_t seed = 0; seed < 4000; ++seed) {
    Rng rng(seed);
    train::AugmentInfo info;
    const EgoSample o = train::augment(s, cfg, rng, &info);
    if (!info.noised) {
      EXPECT_EQ(o.target[2].x, s.target[2].x);
      continue;
    }
    ++noised;
    for (int i = 0; i < 8; ++i) {
      const double dx = o.target[size_t(i)].x - s.target[size_t(i)].x, dy = o.target[size_t(i)].y;
      sum2 += dx * dx + dy * dy, n += 2;
      EXPECT_EQ(o.target[size_t(i)].heading, 0.0);
    }
  }
  EXPECT_NEAR(noised / 4000.0, 0.1, 0.015);  // binomial sd 0.0047
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.3, 0.02);
}

TEST(Augment, RejectsOutOfRangeSettings) {
  train::AugmentConfig cfg;
  cfg.maxTimeShift = 0.8;
  EXPECT_THROW(cfg.validate(), UsageError);
  cfg = {};
  cfg.noiseProb = 1.5;
  EXPECT_THROW(cfg.validate(), UsageError);
}
