// Gaussian focal loss on a hand-computed 3×3 case; the total loss weights; gradients flow.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/train/losses.hpp"

using namespace td::engine;

TEST(Losses, FocalLossThreeByThreeHandComputed) {
  // Target: a peak of 1 in the centre, 0.5 on the edges, 0 in the corners.
  auto gt = torch::tensor({0.f, .5f, 0.f, .5f, 1.f, .5f, 0.f, .5f, 0.f}).view({1, 1, 3, 3});
  auto p = torch::tensor({.1f, .2f, .1f, .2f, .8f, .2f, .1f, .2f, .1f}).view({1, 1, 3, 3});
  auto logits = torch::log(p / (1 - p));
  // centre:  -(1-0.8)^2 log 0.8                       = 0.0089257420
  // corners: -4 · 0.1^2 · (1-0)^4 · log 0.9           = 0.0042144208
  // edges:   -4 · 0.2^2 · (1-0.5)^4 · log 0.8         = 0.0022314355
  // one positive: total / 1
  const double expected = 0.0089257420 + 0.0042144208 + 0.0022314355;
  EXPECT_NEAR(train::gaussianFocalLoss(logits, gt).item<double>(), expected, 1e-7);
  // Two identical scenes: two positives, so the normalised loss is unchanged.
  EXPECT_NEAR(train::gaussianFocalLoss(logits.repeat({2, 1, 1, 1}), gt.repeat({2, 1, 1, 1})).item<double>(),
              expected, 1e-7);
  // No positive: normalised by 1, only the negative terms.
  EXPECT_NEAR(train::gaussianFocalLoss(logits, gt * 0.9).item<double>(),
              -(4 * 0.01 * std::log(0.9) + 4 * 0.04 * std::pow(0.55, 4) * std::log(0.8) +
                0.64 * std::pow(0.1, 4) * std::log(0.2)),
              1e-6);
  EXPECT_THROW(train::gaussianFocalLoss(logits, gt.view({1, 9})), c10::Error);
}

TEST(Losses, FocalReductions) {
  // The same 3×3 case: the per-cell terms sum to S = 0.0153716; one positive, 9 cells.
  auto gt = torch::tensor({0.f, .5f, 0.f, .5f, 1.f, .5f, 0.f, .5f, 0.f}).view({1, 1, 3, 3});
  auto p = torch::tensor({.1f, .2f, .1f, .2f, .8f, .2f, .1f, .2f, .1f}).view({1, 1, 3, 3});
  auto logits = torch::log(p / (1 - p));
  const double S = 0.0089257420 + 0.0042144208 + 0.0022314355;
  using R = train::FocalReduction;
  auto focal = [&](const torch::Tensor& l, const torch::Tensor& g, R r) {
    return train::gaussianFocalLoss(l, g, 2.0, 4.0, 0.0, r).item<double>();
  };
  EXPECT_NEAR(focal(logits, gt, R::Sum), S, 1e-7);            // Eq. 12 as written: the sum over the grid
  EXPECT_NEAR(focal(logits, gt, R::Mean), S / 9, 1e-8);       // per cell
  EXPECT_NEAR(focal(logits, gt, R::Positives), S / 1, 1e-7);  // per positive
  // Two scenes, the second with its peak target lowered to 0.9 (no positive; its cells sum to S2):
  // sum -> (S + S2) / 2 per scene, mean -> (S + S2) / 18, positives -> (S + S2) / 1.
  const double S2 = -(4 * 0.01 * std::log(0.9) + 4 * 0.04 * std::pow(0.55, 4) * std::log(0.8) +
                      0.64 * std::pow(0.1, 4) * std::log(0.2));
  auto l2 = logits.repeat({2, 1, 1, 1});
  auto g2 = torch::cat({gt, gt * 0.9}, 0);
  EXPECT_NEAR(focal(l2, g2, R::Sum), (S + S2) / 2, 1e-7);
  EXPECT_NEAR(focal(l2, g2, R::Mean), (S + S2) / 18, 1e-8);
  EXPECT_NEAR(focal(l2, g2, R::Positives), S + S2, 1e-7);
  // A data-parallel normaliser replaces the positive count only.
  EXPECT_NEAR(train::gaussianFocalLoss(l2, g2, 2.0, 4.0, 4.0, R::Positives).item<double>(), (S + S2) / 4, 1e-7);
  EXPECT_NEAR(train::gaussianFocalLoss(l2, g2, 2.0, 4.0, 4.0, R::Mean).item<double>(), (S + S2) / 18, 1e-8);
  EXPECT_EQ(train::focalReduction("sum"), R::Sum);
  EXPECT_EQ(train::focalReduction("positives"), R::Positives);
  EXPECT_THROW(train::focalReduction("per-pixel"), Error);
}

TEST(Losses, TotalIsWeightedSumAndGradientsFlow) {
  torch::manual_seed(0);
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff net(cfg);
  diffusion::NoiseScheduler sched(cfg.diffusion);
  diffusion::TrajectoryNormalizer norm(cfg.norm);
  train::TrainBatch b;
  b.inputs = {torch::rand({2, 3, cfg.camHeight, cfg.camWidth}), torch::rand({2, 1, cfg.lidarSize, cfg.lidarSize}),
              torch::randn({2, 8}), torch::Tensor()};
  b.trajectory = torch::randn({2, 8, 3});
  b.heatmap = torch::rand({2, 1, cfg.bevSize, cfg.bevSize});
  b.heatmap[0][0][3][3] = 1.0f;
  auto gen = at::detail::createCPUGenerator(7);
  auto L = train::trajDiffLoss(net, sched, norm, b, gen);
  EXPECT_NEAR(L.total.item<double>(), 200 * L.bev.item<double>() + 10 * L.diffusion.item<double>(), 1e-3);
  // The preset's mean-over-the-grid focal loss, and the per-positive figure logged beside it (one
  // positive in scene 0, none in scene 1: the sum over both scenes' cells).
  ASSERT_EQ(cfg.target.focalReduction, "mean");
  const double cells = 2.0 * cfg.bevSize * cfg.bevSize;
  EXPECT_NEAR(L.bevPerPositive.item<double>(), L.bev.item<double>() * cells, 1e-4 * L.bevPerPositive.item<double>());
  EXPECT_FALSE(L.bevPerPositive.requires_grad());
  // An untrained DiT predicts ε = 0, so the diffusion loss is E[ε²] ≈ 1 over 48 values.
  EXPECT_NEAR(L.diffusion.item<double>(), 1.0, 0.5);
  L.total.backward();
  EXPECT_GT(net->trajbev->heatmap_queries.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->dit->final_linear->weight.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->backbone->image_encoder->conv1->weight.grad().abs().sum().item<double>(), 0.0);
}

TEST(Losses, NoiseDrawsAverageIndependentDrawsAgainstOneEncoding) {
  // diffusion.train_noise_draws = M: the diffusion loss is the mean of M·B single-draw losses, draw m of
  // scene i taking (t, ε) from row i·M + m of the generator's [G·M] draws and denoised against scene i's
  // encoding. Computed here one draw at a time; M = 1 is the one-draw loss.
  for (int M : {1, 3}) {
    torch::manual_seed(0);
    auto cfg = model::loadModelConfig("tiny");
    cfg.diffusion.trainNoiseDraws = M;
    model::TrajDiff net(cfg);
    net->eval();  // no dropout: encode() is the same in the loss and here
    {
      // adaLN-Zero starts the DiT at ε̂ = 0 whatever its input; perturbed, a mis-paired draw would show.
      torch::NoGradGuard ng;
      for (auto& p : net->dit->parameters()) p.add_(torch::randn_like(p) * 0.2);
    }
    diffusion::NoiseScheduler sched(cfg.diffusion);
    diffusion::TrajectoryNormalizer norm(cfg.norm);
    train::TrainBatch b;
    const int64_t B = 2;
    b.inputs = {torch::rand({B, 3, cfg.camHeight, cfg.camWidth}), torch::rand({B, 1, cfg.lidarSize, cfg.lidarSize}),
                torch::randn({B, 8}), torch::Tensor()};
    b.trajectory = torch::randn({B, 8, 3}) * 5;
    b.heatmap = torch::rand({B, 1, cfg.bevSize, cfg.bevSize});
    auto gen = at::detail::createCPUGenerator(11);
    const double loss = train::trajDiffLoss(net, sched, norm, b, gen).diffusion.item<double>();

    torch::NoGradGuard ng;
    auto gen2 = at::detail::createCPUGenerator(11);
    auto t = at::randint(sched.trainSteps(), {B * M}, gen2, torch::TensorOptions().dtype(torch::kLong));
    auto eps = at::randn({B * M, 8, 3}, gen2);
    auto enc = net->encode(b.inputs);
    auto x0 = norm.normalize(b.trajectory);
    double sum = 0;
    for (int64_t i = 0; i < B; ++i) {
      model::DitCondition c;
      c.ego = enc.cond.ego.narrow(0, i, 1);
      if (enc.cond.qbev.defined()) c.qbev = enc.cond.qbev.narrow(0, i, 1);
      for (int m = 0; m < M; ++m) {
        const int64_t r = i * M + m;
        auto tr = t.narrow(0, r, 1);
        auto er = eps.narrow(0, r, 1);
        auto pred = net->denoise(sched.qSample(x0.narrow(0, i, 1), er, tr), tr, c);
        sum += torch::mse_loss(pred, er).item<double>();
      }
    }
    EXPECT_NEAR(loss, sum / double(B * M), 1e-5 * sum) << "M = " << M;
    EXPECT_GT(std::abs(loss - 1.0), 1e-3) << "the perturbed DiT still predicts zero noise";
  }
}
