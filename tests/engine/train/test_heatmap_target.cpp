// Gaussian BEV heatmap target (Eq. 11): hand-computed cells, peaks, σ scaling, constant mode.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/train/heatmap_target.hpp"

using namespace td::engine;
using namespace td::engine::train;

namespace {
BevGrid grid16() { return BevGrid{16, 32.0}; }  // 4 m cells
float at(const std::vector<float>& h, int i, int j) { return h[size_t(i) * 16 + j]; }
}  // namespace

TEST(HeatmapTarget, GridConvention) {
  auto g = grid16();
  int i, j;
  ASSERT_TRUE(g.cellOf(10.0, 0.0, i, j));
  EXPECT_EQ(i, 10);  // floor((10 + 32) / 4)
  EXPECT_EQ(j, 8);
  ASSERT_TRUE(g.cellOf(-0.1, -0.1, i, j));  // the ego sits on the corner of cells 7 and 8
  EXPECT_EQ(i, 7);
  EXPECT_EQ(j, 7);
  EXPECT_DOUBLE_EQ(g.centreX(8), 2.0);
  EXPECT_DOUBLE_EQ(g.centreY(0), -30.0);
  EXPECT_FALSE(g.cellOf(32.0, 0.0, i, j));
  EXPECT_FALSE(g.cellOf(0.0, -32.5, i, j));
}

TEST(HeatmapTarget, PeakAndVelocityAwareSigma) {
  model::TargetConfig cfg;  // Γ = 0.25, σ_min = 1
  // One waypoint at (10, 0) moving at 10 m/s: σ = 2.5 m.
  auto h = gaussianHeatmap({10, 0, 0}, {10}, grid16(), cfg);
  EXPECT_FLOAT_EQ(at(h, 10, 8), 1.0f);
  EXPECT_NEAR(at(h, 11, 8), std::exp(-16.0 / (2 * 6.25)), 1e-6);  // 4 m away: exp(-1.28)
  EXPECT_NEAR(at(h, 11, 9), std::exp(-32.0 / (2 * 6.25)), 1e-6);
  // Twice the speed, twice σ: exp(-16 / 50).
  auto h2 = gaussianHeatmap({10, 0, 0}, {20}, grid16(), cfg);
  EXPECT_NEAR(at(h2, 11, 8), std::exp(-0.32), 1e-6);
  EXPECT_GT(at(h2, 11, 8), at(h, 11, 8));
  // Stopped: σ floors at σ_min = 1 m, so the peak survives: exp(-8) next door.
  auto h0 = gaussianHeatmap({10, 0, 0}, {0}, grid16(), cfg);
  EXPECT_FLOAT_EQ(at(h0, 10, 8), 1.0f);
  EXPECT_NEAR(at(h0, 11, 8), std::exp(-8.0), 1e-7);
  // Constant-radius mode (Table 4): σ = 3 whatever the speed.
  cfg.constantSigma = 3.0;
  auto hc = gaussianHeatmap({10, 0, 0}, {20}, grid16(), cfg);
  EXPECT_NEAR(at(hc, 11, 8), std::exp(-16.0 / 18.0), 1e-6);
}

TEST(HeatmapTarget, MaxOverWaypointsAndOutsideSkipped) {
  model::TargetConfig cfg;
  // Two waypoints 8 m apart, σ = 2.5 each: the cell between gets max (not sum) of two equal terms.
  auto h = gaussianHeatmap({2, 0, 0, 10, 0, 0, 100, 0, 0}, {10, 10, 10}, grid16(), cfg);
  int ones = 0;
  for (float v : h) ones += v == 1.0f;
  EXPECT_EQ(ones, 2);  // the waypoint at x = 100 m is off the grid
  EXPECT_NEAR(at(h, 9, 8), std::exp(-16.0 / 12.5), 1e-6);
  for (float v : h) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
  EXPECT_THROW(gaussianHeatmap({1, 2}, {1}, grid16(), cfg), Error);
}

TEST(HeatmapTarget, SpeedsFromPoses) {
  auto v = speedsFromPoses({3, 4, 0, 3, 9, 0});
  ASSERT_EQ(v.size(), 2u);
  EXPECT_FLOAT_EQ(v[0], 10.0f);  // 5 m in 0.5 s
  EXPECT_FLOAT_EQ(v[1], 10.0f);
}
