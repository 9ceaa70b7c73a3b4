// Sampler: an oracle denoiser recovers the clean trajectory; same seed, same bits; trace layout.
#include <gtest/gtest.h>

#include "engine/core/error.hpp"
#include "engine/diffusion/sampler.hpp"

using namespace td::engine;
using namespace td::engine::diffusion;

namespace {
struct Fixture {
  model::ModelConfig cfg;
  NoiseScheduler sched{cfg.diffusion};
  TrajectoryNormalizer norm{cfg.norm};
  torch::Tensor target;  // metres [1, 8, 3]
  Fixture() {
    target = torch::zeros({1, 8, 3});
    for (int i = 0; i < 8; ++i) {
      target[0][i][0] = 2.5f * (i + 1);
      target[0][i][1] = 0.1f * i * i;
      target[0][i][2] = 0.02f * i;
    }
  }
  // ε that points exactly at the target: ε = (x_t - sqrt(ᾱ_t) x0) / sqrt(1 - ᾱ_t).
  Denoiser oracle() {
    return [this](const torch::Tensor& xt, const torch::Tensor& t, int) {
      const double ab = sched.alphasCumprod()[t[0].item<int64_t>()];
      auto x0 = norm.normalize(target).expand_as(xt);
      return (xt - std::sqrt(ab) * x0) / std::sqrt(1 - ab);
    };
  }
};
}  // namespace

TEST(Sampler, NormalizerMapsRangeToUnit) {
  model::NormalizationConfig n;
  TrajectoryNormalizer norm(n);
  auto lo = torch::tensor({float(n.xLo), float(n.yLo), float(n.hLo)});
  auto hi = torch::tensor({float(n.xHi), float(n.yHi), float(n.hHi)});
  EXPECT_TRUE(torch::allclose(norm.normalize(lo), -torch::ones({3}), 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(norm.normalize(hi), torch::ones({3}), 1e-6, 1e-6));
  auto x = torch::randn({4, 8, 3}) * 10;
  EXPECT_TRUE(torch::allclose(norm.denormalize(norm.normalize(x)), x, 1e-4, 1e-4));
}

TEST(Sampler, OracleDenoiserRecoversTarget) {
  Fixture f;
  for (int steps : {1, 5, 20}) {
    SampleOptions o;
    o.steps = steps;
    o.k = 4;
    o.seed = 3;
    auto r = sample(f.sched, f.norm, f.oracle(), o);
    EXPECT_TRUE(torch::allclose(r.trajectories, f.target.expand({4, 8, 3}), 1e-3, 1e-3)) << steps;
    EXPECT_EQ(r.trace.numSteps, steps);
    EXPECT_EQ(r.trace.xt.size(), size_t(steps + 1) * 4 * 8 * 3);
    EXPECT_EQ(r.trace.x0.size(), size_t(steps) * 4 * 8 * 3);
    // With the oracle, every step's predicted x0 is the target (metres).
    EXPECT_NEAR(r.trace.x0At(0, 2)[3 * 7], 20.0f, 1e-3);
    EXPECT_NEAR(r.trace.xtAt(steps, 1)[0], 2.5f, 1e-3);
  }
  SampleOptions o;
  o.sampler = "ddpm";
  o.k = 2;
  auto r = sample(f.sched, f.norm, f.oracle(), o);
  EXPECT_EQ(r.trace.numSteps, 1000);
  EXPECT_TRUE(torch::allclose(r.trajectories, f.target.expand({2, 8, 3}), 1e-2, 1e-2));
}

TEST(Sampler, SameSeedSameBitsDifferentSeedDifferent) {
  Fixture f;
  // A denoiser that is not the oracle, so the noise matters (η > 0 uses fresh noise every step).
  Denoiser d = [](const torch::Tensor& xt, const torch::Tensor&, int) { return 0.5 * xt; };
  SampleOptions o;
  o.k = 10;
  o.eta = 1.0;
  o.seed = 42;
  auto a = sample(f.sched, f.norm, d, o);
  auto b = sample(f.sched, f.norm, d, o);
  EXPECT_TRUE(torch::equal(a.trajectories, b.trajectories));
  EXPECT_EQ(a.trace.xt, b.trace.xt);
  o.seed = 43;
  auto c = sample(f.sched, f.norm, d, o);
  EXPECT_FALSE(torch::equal(a.trajectories, c.trajectories));
}

TEST(Sampler, ResumeFromAStepMatchesTheFullRun) {
  Fixture f;
  Denoiser d = [](const torch::Tensor& xt, const torch::Tensor&, int) { return 0.3 * xt; };
  SampleOptions o;
  o.k = 3;
  o.seed = 5;
  o.eta = 0.5;
  auto full = sample(f.sched, f.norm, d, o);
  // Resume at step 7 from the full run's x_t there: same final trajectories.
  o.startStep = 7;
  o.initial = torch::from_blob(const_cast<float*>(full.trace.xtAt(7, 0)), {3, 8, 3}, torch::kFloat32).clone();
  auto resumed = sample(f.sched, f.norm, d, o);
  EXPECT_TRUE(torch::allclose(resumed.trajectories, full.trajectories, 1e-4, 1e-4));
  EXPECT_EQ(resumed.trace.numSteps, 13);
}

TEST(Sampler, SamplingTimestepsAreTheOnesSampleVisits) {
  Fixture f;
  SampleOptions o;
  o.k = 2;
  o.steps = 5;
  const auto ddim = samplingTimesteps(f.sched, o);
  EXPECT_EQ(ddim, f.sched.ddimTimesteps(5));
  std::vector<int> seen;
  Denoiser d = [&](const torch::Tensor& xt, const torch::Tensor& t, int) {
    seen.push_back(int(t[0].item<int64_t>()));
    return 0.1 * xt;
  };
  auto r = sample(f.sched, f.norm, d, o);
  EXPECT_EQ(seen, ddim);
  EXPECT_EQ(r.trace.timesteps, ddim);
  o.sampler = "ddpm";
  const auto ddpm = samplingTimesteps(f.sched, o);
  ASSERT_EQ(ddpm.size(), size_t(f.sched.trainSteps()));
  EXPECT_EQ(ddpm.front(), f.sched.trainSteps() - 1);
  EXPECT_EQ(ddpm.back(), 0);
  o.sampler = "euler";
  EXPECT_THROW(samplingTimesteps(f.sched, o), Error);
}

TEST(Sampler, NoiseScaleScalesTheStartAndALinearSampler) {
  Fixture f;
  // ε = c·x_t makes every DDIM (η = 0) step linear in x_t, so scaling x_T by s scales every x_t and
  // the result by s (normalised units): x_T ~ N(0, s² I) is the only thing noiseScale changes.
  Denoiser d = [](const torch::Tensor& xt, const torch::Tensor&, int) { return 0.4 * xt; };
  SampleOptions o;
  o.k = 3;
  o.seed = 9;
  o.steps = 5;
  auto one = sample(f.sched, f.norm, d, o);
  o.noiseScale = 0.25;
  auto quarter = sample(f.sched, f.norm, d, o);
  auto start = [&](const SampleResult& r) {
    return f.norm.normalize(torch::from_blob(const_cast<float*>(r.trace.xtAt(0, 0)), {3, 8, 3}).clone());
  };
  EXPECT_TRUE(torch::allclose(start(quarter), 0.25 * start(one), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(f.norm.normalize(quarter.trajectories), 0.25 * f.norm.normalize(one.trajectories),
                              1e-4, 1e-4));
  // The oracle still lands on the target from a cooler start.
  auto r = sample(f.sched, f.norm, f.oracle(), o);
  EXPECT_TRUE(torch::allclose(r.trajectories, f.target.expand({3, 8, 3}), 1e-3, 1e-3));
  o.noiseScale = 0.0;
  EXPECT_THROW(sample(f.sched, f.norm, d, o), Error);
  o.noiseScale = 1.0;
  o.clipSample = -1.0;
  EXPECT_THROW(sample(f.sched, f.norm, d, o), Error);
}

TEST(Sampler, ClipSampleClampsThePredictedCleanTrajectory) {
  Fixture f;
  // ε = 0: x̂_0 = x_t / sqrt(ᾱ_t), far outside ±1 at the first steps; clipped to ±0.5 it stays inside.
  Denoiser zero = [](const torch::Tensor& xt, const torch::Tensor&, int) { return torch::zeros_like(xt); };
  SampleOptions o;
  o.k = 4;
  o.seed = 1;
  o.steps = 4;
  o.clipSample = 0.5;
  auto r = sample(f.sched, f.norm, zero, o);
  for (int s = 0; s < 4; ++s) {
    auto x0 = f.norm.normalize(torch::from_blob(const_cast<float*>(r.trace.x0At(s, 0)), {4, 8, 3}).clone());
    EXPECT_LE(x0.abs().max().item<float>(), 0.5f + 1e-4f) << s;
  }
  o.clipSample = 0.0;
  auto free = sample(f.sched, f.norm, zero, o);
  auto x0 = f.norm.normalize(torch::from_blob(const_cast<float*>(free.trace.x0At(0, 0)), {4, 8, 3}).clone());
  EXPECT_GT(x0.abs().max().item<float>(), 1.0f);
}
