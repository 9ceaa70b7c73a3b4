// Gaussian focal loss on a hand-computed 3×3 case; the total loss weights; gradients flow.
#include <gtest/gtest.h>

#include <cmath>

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

TEST(Losses, TotalIsWeightedSumAndGradientsFlow) {
  torch::manual_seed(0);
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff net(cfg);
  diffusion::NoiseScheduler sched(cfg.diffusion);
  diffusion::TrajectoryNormalizer norm(cfg.norm);
  train::TrainBatch b;
  b.inputs = {torch::rand({2, 3, cfg.camHeight, cfg.camWidth}), torch::rand({2, 1, cfg.lidarSize, cfg.lidarSize}),
              torch::randn({2, 8})};
  b.trajectory = torch::randn({2, 8, 3});
  b.heatmap = torch::rand({2, 1, cfg.bevSize, cfg.bevSize});
  b.heatmap[0][0][3][3] = 1.0f;
  auto gen = at::detail::createCPUGenerator(7);
  auto L = train::trajDiffLoss(net, sched, norm, b, gen);
  EXPECT_NEAR(L.total.item<double>(), 200 * L.bev.item<double>() + 10 * L.diffusion.item<double>(), 1e-3);
  // An untrained DiT predicts ε = 0, so the diffusion loss is E[ε²] ≈ 1 over 48 values.
  EXPECT_NEAR(L.diffusion.item<double>(), 1.0, 0.5);
  L.total.backward();
  EXPECT_GT(net->trajbev->heatmap_queries.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->dit->final_linear->weight.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->backbone->image_encoder->conv1->weight.grad().abs().sum().item<double>(), 0.0);
}
