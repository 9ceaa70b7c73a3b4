// Noise schedules, DDIM timesteps and coefficients, q_sample moments: hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/diffusion/scheduler.hpp"

using namespace td::engine;
using namespace td::engine::diffusion;

namespace {
model::DiffusionConfig linear3() {
  model::DiffusionConfig c;
  c.trainSteps = 3;
  c.schedule = "linear";
  c.betaStart = 0.1;
  c.betaEnd = 0.3;
  return c;
}
}  // namespace

TEST(Scheduler, LinearScheduleHandComputed) {
  NoiseScheduler s(linear3());
  EXPECT_NEAR(s.betas()[0], 0.1, 1e-12);
  EXPECT_NEAR(s.betas()[1], 0.2, 1e-12);
  EXPECT_NEAR(s.betas()[2], 0.3, 1e-12);
  EXPECT_NEAR(s.alphasCumprod()[0], 0.9, 1e-12);
  EXPECT_NEAR(s.alphasCumprod()[1], 0.72, 1e-12);
  EXPECT_NEAR(s.alphasCumprod()[2], 0.504, 1e-12);
  // β̃_1 = (1 - ᾱ_0)/(1 - ᾱ_1) β_1 = 0.1/0.28 · 0.2
  EXPECT_NEAR(s.posteriorVariance(1), 0.1 / 0.28 * 0.2, 1e-12);
}

TEST(Scheduler, ScaledLinearAndCosine) {
  model::DiffusionConfig c;
  c.trainSteps = 1001;
  NoiseScheduler s(c);
  EXPECT_NEAR(s.betas().front(), 1e-4, 1e-12);
  EXPECT_NEAR(s.betas().back(), 0.02, 1e-12);
  const double mid = (std::sqrt(1e-4) + std::sqrt(0.02)) / 2;
  EXPECT_NEAR(s.betas()[500], mid * mid, 1e-12);
  c.schedule = "cosine";
  c.trainSteps = 1000;
  NoiseScheduler cs(c);
  for (int i = 1; i < 1000; ++i) ASSERT_LT(cs.alphasCumprod()[i], cs.alphasCumprod()[i - 1]);
  EXPECT_GT(cs.alphasCumprod()[0], 0.999);
  EXPECT_LT(cs.alphasCumprod()[999], 1e-4);
  c.schedule = "quadratic";
  EXPECT_THROW(NoiseScheduler bad(c), Error);
}

TEST(Scheduler, DdimTimesteps) {
  model::DiffusionConfig c;
  NoiseScheduler s(c);
  auto ts = s.ddimTimesteps(20);
  ASSERT_EQ(ts.size(), 20u);
  EXPECT_EQ(ts.front(), 950);
  EXPECT_EQ(ts[1], 900);
  EXPECT_EQ(ts.back(), 0);
  c.trainSteps = 10;
  NoiseScheduler s10(c);
  EXPECT_EQ(s10.ddimTimesteps(3), (std::vector<int>{6, 3, 0}));
  EXPECT_THROW(s10.ddimTimesteps(0), Error);
  EXPECT_THROW(s10.ddimTimesteps(11), Error);
}

TEST(Scheduler, DdimCoefficientsHandComputed) {
  NoiseScheduler s(linear3());
  auto c0 = s.ddimCoefficients(2, 0, 0.0);
  EXPECT_NEAR(c0.alphaBar, 0.504, 1e-12);
  EXPECT_NEAR(c0.alphaBarPrev, 0.9, 1e-12);
  EXPECT_EQ(c0.sigma, 0.0);
  EXPECT_NEAR(c0.dirCoef, std::sqrt(0.1), 1e-12);
  auto c1 = s.ddimCoefficients(2, 0, 1.0);
  // σ² = (1-0.9)/(1-0.504) · (1 - 0.504/0.9) = 0.0887097
  EXPECT_NEAR(c1.sigma * c1.sigma, 0.1 / 0.496 * 0.44, 1e-12);
  EXPECT_NEAR(c1.dirCoef, std::sqrt(0.1 - 0.1 / 0.496 * 0.44), 1e-12);
  auto last = s.ddimCoefficients(0, -1, 0.0);  // ᾱ_{-1} = 1: the last step returns x0
  EXPECT_EQ(last.alphaBarPrev, 1.0);
  EXPECT_EQ(last.dirCoef, 0.0);
  auto x0 = torch::tensor({1.5f}), eps = torch::tensor({0.3f});
  EXPECT_NEAR(s.ddimStep(x0, eps, last, {}).item<float>(), 1.5f, 1e-7);
  auto x = s.ddimStep(x0, eps, c0, {});
  EXPECT_NEAR(x.item<float>(), std::sqrt(0.9) * 1.5 + std::sqrt(0.1) * 0.3, 1e-6);
  // predictX0 inverts q_sample exactly.
  auto xt = s.qSample(x0.view({1, 1}), eps.view({1, 1}), torch::tensor({int64_t(2)}));
  EXPECT_NEAR(xt.item<float>(), std::sqrt(0.504) * 1.5 + std::sqrt(0.496) * 0.3, 1e-6);
  EXPECT_NEAR(s.predictX0(xt, eps.view({1, 1}), 2).item<float>(), 1.5f, 1e-6);
}

TEST(Scheduler, QSampleMeanAndVariance) {
  model::DiffusionConfig c;
  NoiseScheduler s(c);
  const int64_t n = 200000;
  auto x0 = torch::full({n, 1}, 0.7f);
  auto t = torch::full({n}, int64_t(300));
  auto xt = s.qSample(x0, torch::randn({n, 1}), t);
  const double ab = s.alphasCumprod()[300];
  EXPECT_NEAR(xt.mean().item<double>(), std::sqrt(ab) * 0.7, 0.01);
  EXPECT_NEAR(xt.var().item<double>(), 1 - ab, 0.01);
}

TEST(Scheduler, DdpmStepAtZeroIsTheMean) {
  NoiseScheduler s(linear3());
  auto xt = torch::tensor({2.0f}), eps = torch::tensor({0.5f});
  auto out = s.ddpmStep(xt, eps, 0, torch::tensor({100.0f}));
  // Eq. 5 at t = 0: (x - β0/sqrt(1-ᾱ0) ε)/sqrt(α0), no noise.
  EXPECT_NEAR(out.item<float>(), (2.0 - 0.1 / std::sqrt(0.1) * 0.5) / std::sqrt(0.9), 1e-6);
}
