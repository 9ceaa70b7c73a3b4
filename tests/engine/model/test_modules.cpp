// Shapes of every module on the tiny preset, ablation switches, attention capture, bad shapes.
#include <gtest/gtest.h>

#include <algorithm>

#include "engine/model/batch_norm.hpp"
#include "engine/model/fast_ops.hpp"
#include "engine/model/trajdiff.hpp"

using namespace td::engine;
using namespace td::engine::model;

namespace {
SceneBatch randomBatch(const ModelConfig& c, int64_t B) {
  return {torch::rand({B, 3, c.camHeight, c.camWidth}), torch::rand({B, 1, c.lidarSize, c.lidarSize}),
          torch::randn({B, 8}), torch::Tensor()};
}
}  // namespace

TEST(Modules, TinyShapes) {
  torch::manual_seed(0);
  auto c = loadModelConfig("tiny");
  TrajDiff net(c);
  net->eval();
  auto b = randomBatch(c, 2);
  auto bb = net->backbone(b.camera, b.lidar);
  EXPECT_EQ(bb.bev.sizes(), (std::vector<int64_t>{2, c.dModel, c.bevSize, c.bevSize}));
  auto enc = net->encode(b);
  EXPECT_EQ(enc.heatmap_logits.sizes(), (std::vector<int64_t>{2, 1, c.bevSize, c.bevSize}));
  EXPECT_EQ(enc.traj_bev.sizes(), (std::vector<int64_t>{2, c.dModel, c.bevSize, c.bevSize}));
  EXPECT_EQ(enc.ego.sizes(), (std::vector<int64_t>{2, c.dModel}));
  EXPECT_EQ(enc.cond.ego.sizes(), (std::vector<int64_t>{2, c.dModel}));
  EXPECT_EQ(enc.cond.qbev.sizes(), (std::vector<int64_t>{2, c.qformerQueries, c.dModel}));
  auto cond = enc.cond.repeat(3);
  EXPECT_EQ(cond.ego.size(0), 6);
  auto eps = net->denoise(torch::randn({6, 8, 3}), torch::full({6}, 500, torch::kLong), cond);
  EXPECT_EQ(eps.sizes(), (std::vector<int64_t>{6, 8, 3}));
  // adaLN-Zero + zero final layer: an untrained DiT predicts exactly zero noise.
  EXPECT_EQ(eps.abs().max().item<float>(), 0.0f);
  // N = H·W/16 heatmap queries.
  EXPECT_EQ(net->trajbev->heatmap_queries.size(0), c.bevSize * c.bevSize / 16);
}

TEST(Modules, AblationSwitches) {
  auto c = loadModelConfig("tiny");
  auto full = parameterBreakdown(*TrajDiff(c))["total"];
  for (int which = 0; which < 3; ++which) {
    auto a = c;
    if (which == 0) a.useTrajBev = false;
    if (which == 1) a.useEgoBev = false;
    if (which == 2) a.useBevCrossAttn = false;
    TrajDiff net(a);
    auto enc = net->encode(randomBatch(a, 1));
    EXPECT_EQ(enc.heatmap_logits.defined(), a.useTrajBev);
    EXPECT_EQ(enc.cond.qbev.defined(), a.useBevCrossAttn);
    auto eps = net->denoise(torch::randn({1, 8, 3}), torch::full({1}, 10, torch::kLong), enc.cond);
    EXPECT_EQ(eps.sizes(), (std::vector<int64_t>{1, 8, 3}));
    EXPECT_LT(parameterBreakdown(*net)["total"], full);
  }
}

TEST(Modules, AttentionCaptureOffByDefaultAndComplete) {
  torch::manual_seed(1);
  auto c = loadModelConfig("tiny");
  TrajDiff net(c);
  net->eval();
  auto b = randomBatch(c, 1);
  AttentionCapture cap;
  ForwardContext ctx{&cap};
  auto enc = net->encode(b, &ctx);
  cap.currentStep = 0;
  net->denoise(torch::randn({1, 8, 3}), torch::full({1}, 5, torch::kLong), enc.cond, &ctx);
  std::map<std::string, int> seen;
  for (auto& r : cap.records) {
    seen[r.module]++;
    auto sums = r.weights.sum(-1);
    EXPECT_TRUE(torch::allclose(sums, torch::ones_like(sums), 1e-4, 1e-5)) << r.module;
    EXPECT_EQ(r.weights.size(1), r.module.rfind("backbone", 0) == 0 ? c.backbone.gptHeads : c.heads);
  }
  const int HW = c.bevSize * c.bevSize;
  for (auto& r : cap.records) {
    if (r.module == "heatmap_encoder.cross") {
      EXPECT_EQ(r.weights.size(2), HW / 16);
      EXPECT_EQ(r.weights.size(3), HW + 1);  // BEV cells + the ego token
    }
    if (r.module == "dit.self") {
      EXPECT_EQ(r.weights.size(2), 8);
      EXPECT_EQ(r.step, 0);
    }
    if (r.module == "dit.cross") {
      EXPECT_EQ(r.weights.size(3), c.qformerQueries);
    }
  }
  EXPECT_EQ(seen["heatmap_encoder.cross"], c.heatmapLayers);
  EXPECT_EQ(seen["heatmap_encoder.self"], c.heatmapLayers);
  EXPECT_EQ(seen["ego_bev.cross"], c.egoBevLayers);
  EXPECT_EQ(seen["qformer.cross"], c.qformerLayers);
  EXPECT_EQ(seen["dit.self"], c.ditDepth);
  EXPECT_EQ(seen["dit.cross"], c.ditDepth);
  // Off: a forward without a sink records nothing and gives the same numbers.
  auto enc2 = net->encode(b);
  EXPECT_TRUE(torch::equal(enc.heatmap_logits, enc2.heatmap_logits));
}

TEST(Modules, OneSceneConditionAndTimestepBroadcastOverSamples) {
  // Sampling passes Q̂_ego as [1, C] and t as [1]: the same ε as the condition repeated K times.
  auto c = loadModelConfig("tiny");
  torch::manual_seed(5);
  TrajDiff net(c);
  {
    torch::NoGradGuard ng;  // adaLN-Zero starts at zero: give the blocks something to modulate
    for (auto& p : net->dit->named_parameters())
      if (p.key().find("adaLN") != std::string::npos || p.key().find("final_linear") != std::string::npos)
        p.value().normal_(0, 0.02);
  }
  net->eval();
  torch::NoGradGuard ng;
  auto enc = net->encode(randomBatch(c, 1));
  auto xt = torch::randn({4, 8, 3});
  auto full = enc.cond;
  full.ego = enc.cond.ego.repeat_interleave(4, 0);
  auto a = net->denoise(xt, torch::full({4}, 321, torch::kLong), full);
  auto b = net->denoise(xt, torch::full({1}, 321, torch::kLong), enc.cond.repeat(4));
  EXPECT_EQ(enc.cond.repeat(4).ego.size(0), 1);  // one scene: broadcast, no copy
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-6);
  EXPECT_GT(a.abs().max().item<double>(), 1e-3);
}

TEST(Modules, BadShapesGiveClearErrors) {
  auto c = loadModelConfig("tiny");
  TrajDiff net(c);
  auto b = randomBatch(c, 1);
  b.camera = torch::rand({1, 3, 64, 64});
  try {
    net->encode(b);
    FAIL();
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera must be [B, 3, 32, 128]"), std::string::npos) << e.what();
  }
  auto enc = net->encode(randomBatch(c, 1));
  auto enc2 = net->encode(randomBatch(c, 2));
  try {
    net->denoise(torch::randn({3, 8, 3}), torch::full({3}, 1, torch::kLong), enc2.cond);  // 2 scenes, 3 rows
    FAIL();
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("repeat the condition"), std::string::npos);
  }
  try {
    net->denoise(torch::randn({2, 8, 3}), torch::full({3}, 1, torch::kLong), enc.cond);  // t neither [B] nor [1]
    FAIL();
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("t must be [B] or [1]"), std::string::npos);
  }
  EXPECT_THROW(net->denoise(torch::randn({1, 7, 3}), torch::full({1}, 1, torch::kLong), enc.cond), c10::Error);
}

// bf16 inference (ops::MatmulPrecision::Bf16): encode() runs a bf16 copy of the backbone, close to the
// float one, not among the model's parameters, rebuilt once the float weights change; with gradients
// recorded the float backbone runs whatever the scope says.
TEST(Modules, Bf16EncodeRunsARefreshedBf16CopyOfTheBackbone) {
  torch::manual_seed(4);
  auto c = loadModelConfig("tiny");
  TrajDiff net(c);
  net->eval();
  const size_t params = net->parameters().size();
  auto b = randomBatch(c, 1);
  auto relErr = [](const torch::Tensor& x, const torch::Tensor& ref) {
    return (x - ref).abs().max().item<double>() / std::max(1e-12, ref.abs().max().item<double>());
  };
  torch::Tensor fp32, bf16;
  {
    torch::NoGradGuard ng;
    fp32 = net->encode(b).bev;
    ops::MatmulPrecisionScope scope(ops::MatmulPrecision::Bf16);
    bf16 = net->encode(b).bev;
  }
  EXPECT_EQ(bf16.scalar_type(), torch::kFloat);
  const double err = relErr(bf16, fp32);
  EXPECT_GT(err, 1e-4);  // it really ran in bf16 (8 significant bits)
  EXPECT_LT(err, 0.1);
  EXPECT_EQ(net->parameters().size(), params);  // the copy is not registered
  for (const auto& p : net->parameters()) EXPECT_EQ(p.scalar_type(), torch::kFloat);
  // A weight update (an optimiser step, a checkpoint load) reaches the copy.
  {
    torch::NoGradGuard ng;
    for (auto& p : net->backbone->parameters()) p.mul_(1.5);
    auto changed = net->encode(b).bev;
    ops::MatmulPrecisionScope scope(ops::MatmulPrecision::Bf16);
    auto changedBf16 = net->encode(b).bev;
    EXPECT_LT(relErr(changedBf16, changed), 0.1);
    EXPECT_GT(relErr(changedBf16, bf16), 0.1);  // not the stale copy's output
  }
  // Gradients on: the float backbone (training never sees the copy).
  ops::MatmulPrecisionScope scope(ops::MatmulPrecision::Bf16);
  auto graded = net->encode(b).bev;
  torch::NoGradGuard ng;
  ops::MatmulPrecisionScope fp(ops::MatmulPrecision::Fp32);
  EXPECT_LT(relErr(graded.detach(), net->encode(b).bev), 1e-5);  // float (LibTorch's ops vs the fast paths)
}

// A model built in inference mode (the studio's random-init models) has no version counters: the bf16
// copy still follows its weights (copied again at every encode).
TEST(Modules, Bf16EncodeOfAModelBuiltInInferenceMode) {
  c10::InferenceMode im;
  torch::manual_seed(6);
  auto c = loadModelConfig("tiny");
  TrajDiff net(c);
  net->eval();
  auto b = randomBatch(c, 1);
  ops::MatmulPrecisionScope scope(ops::MatmulPrecision::Bf16);
  auto before = net->encode(b).bev;
  for (auto& p : net->backbone->parameters()) p.mul_(1.5);
  auto after = net->encode(b).bev;
  EXPECT_GT((after - before).abs().max().item<float>(), 1e-3f);
}

TEST(Modules, BatchNormActAtInferenceMatchesLibTorchsOps) {
  torch::manual_seed(12);
  torch::nn::BatchNorm2d bn(6), rbn(6);
  {
    torch::NoGradGuard ng;
    for (auto* m : {&bn, &rbn}) {
      (*m)->running_mean.copy_(torch::randn({6}));
      (*m)->running_var.copy_(torch::rand({6}) + 0.5);
      (*m)->weight.copy_(torch::randn({6}));
      (*m)->bias.copy_(torch::randn({6}));
    }
  }
  bn->eval();
  rbn->eval();
  auto x = torch::randn({2, 6, 5, 7}), r = torch::randn({2, 6, 5, 7});
  torch::NoGradGuard ng;
  auto plain = [&](bool relu, bool res, bool resBn) {
    auto y = bn->forward(x);
    if (res) y = y + (resBn ? rbn->forward(r) : r);
    return relu ? torch::relu(y) : y;
  };
  for (bool relu : {false, true})
    for (int mode = 0; mode < 3; ++mode) {
      const bool res = mode > 0, resBn = mode == 2;
      auto xc = x.clone();  // held here too: batchNormAct must not write into it
      auto y = batchNormAct(*bn, xc, relu, res ? r : torch::Tensor(), resBn ? rbn.get() : nullptr);
      EXPECT_LT((y - plain(relu, res, resBn)).abs().max().item<double>(), 1e-5) << relu << " " << mode;
      EXPECT_TRUE(torch::equal(xc, x));
      // A temporary (a convolution's output) is overwritten: same values, no new tensor.
      auto t = x.clone();
      const void* data = t.data_ptr();
      auto yt = batchNormAct(*bn, std::move(t), relu, res ? r : torch::Tensor(), resBn ? rbn.get() : nullptr);
      EXPECT_EQ(yt.data_ptr(), data);
      EXPECT_TRUE(torch::equal(yt, y));
    }
  // Training mode: LibTorch's batch statistics (the running ones are updated as by bn->forward).
  bn->train();
  auto before = bn->running_mean.clone();
  auto yTrain = batchNormAct(*bn, x, true);
  EXPECT_FALSE(torch::equal(bn->running_mean, before));
  const std::vector<int64_t> dims{0, 2, 3}, shape{1, 6, 1, 1};
  auto mean = x.mean(dims, true), var = (x - mean).pow(2).mean(dims, true);
  auto expected = torch::relu((x - mean) / torch::sqrt(var + 1e-5) * bn->weight.view(shape) + bn->bias.view(shape));
  EXPECT_LT((yTrain - expected).abs().max().item<double>(), 1e-5);
}
