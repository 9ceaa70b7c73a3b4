// Learning test: the tiny preset overfits one fixed batch — total loss falls by ≥ 90%, 20-step DDIM
// samples land within 0.75 m ADE of their own scene's target and at least 4× closer to it than to any
// other scene's (the four targets are metres apart).
#include <gtest/gtest.h>

#include <cmath>

#include "engine/diffusion/sampler.hpp"
#include "engine/train/heatmap_target.hpp"
#include "engine/train/losses.hpp"

using namespace td::engine;

namespace {
// A fixed evaluation of the objective: the same (t, ε) draws before and after training.
double evalLoss(model::TrajDiff& net, const diffusion::NoiseScheduler& s, const diffusion::TrajectoryNormalizer& n,
                const train::TrainBatch& b) {
  torch::NoGradGuard ng;
  double sum = 0;
  for (int r = 0; r < 8; ++r) {
    auto gen = at::detail::createCPUGenerator(1000 + r);
    sum += train::trajDiffLoss(net, s, n, b, gen).total.item<double>();
  }
  return sum / 8;
}
}  // namespace

TEST(Overfit, TinyPresetMemorisesOneBatch) {
  torch::manual_seed(0);
  at::set_num_threads(1);  // tiny tensors: intra-op threads only add synchronisation
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff net(cfg);
  diffusion::NoiseScheduler sched(cfg.diffusion);
  diffusion::TrajectoryNormalizer norm(cfg.norm);
  const int B = 4;
  train::TrainBatch b;
  b.inputs = {torch::rand({B, 3, cfg.camHeight, cfg.camWidth}), torch::rand({B, 1, cfg.lidarSize, cfg.lidarSize}),
              torch::zeros({B, 8}), torch::Tensor()};
  b.trajectory = torch::zeros({B, 8, 3});
  b.heatmap = torch::zeros({B, 1, cfg.bevSize, cfg.bevSize});
  // Four distinct drives: straight at 4 and 10 m/s, gentle left and right curves.
  const double speed[B] = {4, 10, 7, 7}, curv[B] = {0, 0, 0.03, -0.03};
  train::BevGrid grid{cfg.bevSize, cfg.lidarRange};
  for (int s = 0; s < B; ++s) {
    b.inputs.status[s][1] = 1.0f;  // command: forward
    b.inputs.status[s][4] = float(speed[s]);
    std::vector<float> poses;
    for (int i = 0; i < 8; ++i) {
      const double d = speed[s] * 0.5 * (i + 1), h = curv[s] * d;
      const double x = std::abs(curv[s]) > 0 ? std::sin(h) / curv[s] : d;
      const double y = std::abs(curv[s]) > 0 ? (1 - std::cos(h)) / curv[s] : 0;
      b.trajectory[s][i][0] = float(x);
      b.trajectory[s][i][1] = float(y);
      b.trajectory[s][i][2] = float(h);
      poses.insert(poses.end(), {float(x), float(y), float(h)});
    }
    auto hm = train::gaussianHeatmap(poses, std::vector<float>(8, float(speed[s])), grid, cfg.target);
    b.heatmap[s][0].copy_(torch::from_blob(hm.data(), {cfg.bevSize, cfg.bevSize}, torch::kFloat32));
  }
  net->train();
  const double before = evalLoss(net, sched, norm, b);
  torch::optim::AdamW opt(net->parameters(), torch::optim::AdamWOptions(2e-3).weight_decay(0.0));
  auto gen = at::detail::createCPUGenerator(1);
  const int kSteps = 2000;
  for (int step = 0; step < kSteps; ++step) {
    // Cosine decay to zero: the last steps refine ε at small t, which is what the 0.5 m ADE needs.
    for (auto& g : opt.param_groups())
      static_cast<torch::optim::AdamWOptions&>(g.options()).lr(2e-3 * 0.5 * (1 + std::cos(M_PI * step / kSteps)));
    auto L = train::trajDiffLoss(net, sched, norm, b, gen);
    opt.zero_grad();
    L.total.backward();
    torch::nn::utils::clip_grad_norm_(net->parameters(), 1.0);
    opt.step();
    if (step % 100 == 0) std::cout << "step " << step << " loss " << L.total.item<double>() << std::endl;
  }
  net->eval();
  const double after = evalLoss(net, sched, norm, b);
  RecordProperty("loss_before", std::to_string(before));
  RecordProperty("loss_after", std::to_string(after));
  std::cout << "total loss " << before << " -> " << after << "\n";
  EXPECT_LT(after, 0.1 * before);

  // 20-step DDIM from pure noise, 4 samples per scene, ADE against the memorised target.
  torch::NoGradGuard ng;
  auto enc = net->encode(b.inputs);
  double worst = 0;
  for (int s = 0; s < B; ++s) {
    model::DitCondition c;
    c.ego = enc.cond.ego.narrow(0, s, 1);
    c.qbev = enc.cond.qbev.narrow(0, s, 1);
    auto cond = c.repeat(4);
    diffusion::SampleOptions o;
    o.k = 4;
    o.seed = 10 + s;
    auto r = diffusion::sample(sched, norm,
                               [&](const torch::Tensor& xt, const torch::Tensor& t, int) {
                                 return net->denoise(xt, t, cond);
                               },
                               o);
    auto adeTo = [&](int target) {
      auto diff = r.trajectories.narrow(2, 0, 2) - b.trajectory[target].narrow(1, 0, 2).unsqueeze(0);
      return diff.norm(2, 2).mean().item<double>();
    };
    const double ade = adeTo(s);
    double nearestOther = 1e9;
    for (int o2 = 0; o2 < B; ++o2)
      if (o2 != s) nearestOther = std::min(nearestOther, adeTo(o2));
    std::cout << "scene " << s << " ADE " << ade << " m (nearest other target " << nearestOther << " m)\n";
    worst = std::max(worst, ade);
    // Where the ADE bound alone could pass by luck on nearby targets, this needs the condition to be used.
    EXPECT_LT(4 * ade, nearestOther) << "scene " << s;
  }
  // One seed, and LibTorch picks other kernels (other rounding) on other CPUs: the bound leaves room for
  // that (docs/results.md "Learning test"), not for a model that did not learn.
  EXPECT_LT(worst, 0.75);
}
