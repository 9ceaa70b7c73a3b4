// Planner service: same seed bit-identical, K samples as one batch, trace/heatmap/attention filled,
// bad inputs rejected with a clear message, the medoid choice.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/planner.hpp"

using namespace td::engine;

namespace {
runtime::PlanInput input(const model::ModelConfig& c) {
  runtime::PlanInput in;
  in.camWidth = c.camWidth;
  in.camHeight = c.camHeight;
  in.cameraRgb.resize(size_t(c.camWidth) * c.camHeight * 3);
  for (size_t i = 0; i < in.cameraRgb.size(); ++i) in.cameraRgb[i] = uint8_t((i * 37) % 251);
  in.lidarSize = c.lidarSize;
  in.lidarBev.assign(size_t(c.lidarSize) * c.lidarSize, 0.0f);
  for (size_t i = 0; i < in.lidarBev.size(); i += 7) in.lidarBev[i] = 0.6f;
  in.status = {0, 1, 0, 0, 8.0f, 0, 0.2f, 0};
  return in;
}
}  // namespace

TEST(Planner, DeterministicAndComplete) {
  auto cfg = model::loadModelConfig("tiny");
  auto p = runtime::Planner::fromConfig(cfg, 5);
  runtime::PlanRequest req;
  req.k = 6;
  req.seed = 99;
  req.captureAttention = true;
  auto a = p->plan(input(cfg), req);
  auto b = p->plan(input(cfg), req);
  EXPECT_EQ(a.trajectories, b.trajectories);
  EXPECT_EQ(a.trace.xt, b.trace.xt);
  EXPECT_EQ(a.k, 6);
  EXPECT_EQ(a.trajectories.size(), 6u * 8 * 3);
  EXPECT_EQ(a.trace.numSteps, 20);
  EXPECT_EQ(a.trace.timesteps.front(), 950);
  EXPECT_EQ(a.heatmapSize, cfg.bevSize);
  EXPECT_EQ(a.heatmap.size(), size_t(cfg.bevSize) * cfg.bevSize);
  int ditSelf = 0;
  for (auto& m : a.attention) ditSelf += m.module == "dit.self";
  EXPECT_EQ(ditSelf, 20 * cfg.ditDepth);  // every step, every block
  req.seed = 100;
  auto c = p->plan(input(cfg), req);
  EXPECT_NE(a.trajectories, c.trajectories);
  // Capture off: no attention, same trajectories.
  req.seed = 99;
  req.captureAttention = false;
  auto d = p->plan(input(cfg), req);
  EXPECT_TRUE(d.attention.empty());
  EXPECT_EQ(d.trajectories, a.trajectories);
}

TEST(Planner, PerSampleNoiseMakesSampleIIndependentOfK) {
  // The evaluation protocol's draw: sample i of a K-sample plan is the same for every K, so a K = 1 plan
  // is sample 0 of a K = 5 plan (DDIM eta 0 and eta 1, whose every step draws noise too).
  auto cfg = model::loadModelConfig("tiny");
  auto p = runtime::Planner::fromConfig(cfg, 5);
  for (double eta : {0.0, 1.0}) {
    runtime::PlanRequest req;
    req.seed = 42;
    req.steps = 4;
    req.eta = eta;
    req.perSampleNoise = true;
    req.k = 1;
    const auto one = p->plan(input(cfg), req);
    req.k = 5;
    const auto five = p->plan(input(cfg), req);
    req.k = 3;
    const auto three = p->plan(input(cfg), req);
    const size_t n = size_t(cfg.numPoses) * 3;
    for (size_t i = 0; i < n; ++i) {
      EXPECT_NEAR(five.trajectories[i], one.trajectories[i], 1e-5) << "eta " << eta << " value " << i;
      EXPECT_NEAR(five.trajectories[2 * n + i], three.trajectories[2 * n + i], 1e-5) << "eta " << eta;
    }
    // The samples still differ from each other, and from the shared-generator draw.
    EXPECT_NE(std::vector<float>(five.trajectories.begin(), five.trajectories.begin() + n),
              std::vector<float>(five.trajectories.begin() + n, five.trajectories.begin() + 2 * n));
    req.perSampleNoise = false;
    const auto shared = p->plan(input(cfg), req);
    EXPECT_NE(shared.trajectories, three.trajectories);
  }
}

TEST(Planner, BadInputsAreClearErrors) {
  auto cfg = model::loadModelConfig("tiny");
  auto p = runtime::Planner::fromConfig(cfg, 5);
  auto in = input(cfg);
  in.camWidth = 64;
  try {
    p->plan(in, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera must be 128x32"), std::string::npos) << e.what();
  }
  runtime::PlanRequest req;
  req.k = 0;
  EXPECT_THROW(p->plan(input(cfg), req), Error);
  EXPECT_THROW(runtime::Planner::fromConfig(cfg, 1, "tpu"), Error);
  EXPECT_THROW(runtime::Planner::load("/nonexistent/x.ckpt"), InputError);
}

// bf16 denoising (PlanRequest::precision) with the trained demo checkpoint (small preset): deterministic,
// a different computation from fp32, and the same plans to within centimetres (docs/model.md
// "Precision": 2.5 cm median ADE over 30 test scenes); unknown names are clear errors.
TEST(Planner, Bf16PrecisionIsDeterministicAndCloseToFp32) {
  auto p = runtime::Planner::load(std::string(TD_SOURCE_DIR) + "/assets/demo/trajdiff_small.ckpt");
  const auto& cfg = p->config();
  runtime::PlanRequest req;
  req.k = 6;
  req.seed = 99;
  const auto fp32 = p->plan(input(cfg), req);
  req.precision = "bf16";
  const auto a = p->plan(input(cfg), req), b = p->plan(input(cfg), req);
  EXPECT_EQ(a.trajectories, b.trajectories);
  ASSERT_EQ(a.trajectories.size(), fp32.trajectories.size());
  // Displacement between the fp32 and bf16 waypoints, over all samples: mean (ADE) and largest.
  double sum = 0, largest = 0;
  const size_t waypoints = a.trajectories.size() / 3;
  for (size_t i = 0; i < waypoints; ++i) {
    const double d = std::hypot(a.trajectories[3 * i] - fp32.trajectories[3 * i],
                                a.trajectories[3 * i + 1] - fp32.trajectories[3 * i + 1]);
    sum += d;
    largest = std::max(largest, d);
  }
  EXPECT_GT(largest, 0.0);            // the products really ran in bf16
  EXPECT_LT(sum / waypoints, 0.1);    // metres
  EXPECT_LT(largest, 0.5);
  // The backbone ran in bf16 too: the heatmap (a sigmoid) moves, a little.
  ASSERT_EQ(a.heatmap.size(), fp32.heatmap.size());
  float heatmapDiff = 0;
  for (size_t i = 0; i < a.heatmap.size(); ++i) heatmapDiff = std::max(heatmapDiff, std::abs(a.heatmap[i] - fp32.heatmap[i]));
  EXPECT_GT(heatmapDiff, 0.f);
  EXPECT_LT(heatmapDiff, 0.1f);
  req.precision = "fp16";
  try {
    p->plan(input(cfg), req);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown precision 'fp16'"), std::string::npos) << e.what();
  }
}

TEST(Planner, MedoidIsTheCentralSample) {
  // Three 1-pose "trajectories" at x = 0, 1, 10: the medoid is x = 1.
  std::vector<float> tr = {0, 0, 0, 1, 0, 0, 10, 0, 0};
  EXPECT_EQ(runtime::medoidIndex(tr, 3, 1), 1);
}
