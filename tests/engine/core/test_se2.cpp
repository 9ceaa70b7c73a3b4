// SE2 pose algebra against hand-computed values.
#include <gtest/gtest.h>

#include "engine/core/se2.hpp"

using td::engine::kPi;
using td::engine::Pose2;
using td::engine::wrapAngle;

TEST(Se2, WrapAngle) {
  EXPECT_NEAR(wrapAngle(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrapAngle(-3 * kPi / 2), kPi / 2, 1e-12);
  EXPECT_NEAR(wrapAngle(kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(0.3), 0.3, 1e-12);
}

TEST(Se2, ComposeAndRelative) {
  // Ego at (10, 5) facing +y; a point 2 m ahead of it is at (10, 7) globally.
  Pose2 ego(10, 5, kPi / 2);
  Pose2 ahead = ego.compose(Pose2(2, 0, 0));
  EXPECT_NEAR(ahead.x, 10, 1e-12);
  EXPECT_NEAR(ahead.y, 7, 1e-12);
  EXPECT_NEAR(ahead.heading, kPi / 2, 1e-12);
  // Global (9, 5) is 1 m to the ego's left: relative (0, 1).
  Pose2 rel = ego.relative(Pose2(9, 5, kPi));
  EXPECT_NEAR(rel.x, 0, 1e-12);
  EXPECT_NEAR(rel.y, 1, 1e-12);
  EXPECT_NEAR(rel.heading, kPi / 2, 1e-12);
  auto p = ego.applyInverse(ego.apply({3.0, -1.5}));
  EXPECT_NEAR(p.x(), 3.0, 1e-12);
  EXPECT_NEAR(p.y(), -1.5, 1e-12);
  Pose2 id = ego.compose(ego.inverse());
  EXPECT_NEAR(id.x, 0, 1e-12);
  EXPECT_NEAR(id.y, 0, 1e-12);
}
