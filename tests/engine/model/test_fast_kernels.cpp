// The fused inference kernels (engine/model/fast_kernels.*): the packed GEMM and its weight cache, the
// fused epilogues, LayerNorm + modulation, gated residuals and the short-attention kernel, against
// hand-computed values and float64 references; and that the DiT's step really runs through them.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include "engine/model/config.hpp"
#include "engine/model/fast_kernels.hpp"
#include "engine/model/fast_ops.hpp"
#include "engine/model/tb_dit.hpp"

using namespace td::engine::model;

namespace {
double relErr(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kDouble) - b.to(torch::kDouble)).abs().max().item<double>() /
         std::max(1.0, b.abs().max().item<double>());
}
torch::Tensor reference(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  auto y = torch::matmul(x.to(torch::kDouble), w.to(torch::kDouble).t());
  if (b.defined()) y = y + b.to(torch::kDouble);
  return y;
}
// A tiny-preset TB-DiT in eval mode with every weight drawn from N(0, 0.2) (adaLN-Zero starts at zero:
// give the blocks something to do).
TbDit randomTinyDit(const ModelConfig& cfg) {
  TbDit dit(cfg);
  dit->eval();
  torch::NoGradGuard ng;
  for (auto& p : dit->parameters()) p.normal_(0, 0.2);
  return dit;
}
// One scene's condition as TbDit::condition() hands it over: Q̂_ego [1, C], Q_BEV [1, M, C] and each
// block's cross-attention keys and values projected from it.
DitCondition randomScene(TbDit& dit, const ModelConfig& cfg) {
  torch::NoGradGuard ng;
  DitCondition cond;
  cond.ego = torch::randn({1, cfg.dModel});
  if (cfg.useBevCrossAttn) {
    cond.qbev = torch::randn({1, cfg.qformerQueries, cfg.dModel});
    for (auto& b : *dit->blocks) {
      auto kv = b->as<DitBlock>()->cross_attn->projectKeyValue(cond.qbev, cond.qbev);
      cond.crossK.push_back(kv.first);
      cond.crossV.push_back(kv.second);
    }
  }
  return cond;
}
torch::Tensor geluRef(const torch::Tensor& x) {
  auto d = x.to(torch::kDouble);
  return 0.5 * d * (1 + torch::tanh(std::sqrt(2.0 / M_PI) * (d + 0.044715 * d * d * d)));
}
}  // namespace

// Weights here are made outside inference mode, as a module's parameters are: the packed path caches
// only tensors with a version counter. Products run under NoGradGuard.
TEST(FastKernels, PackedLinearHandComputed) {
  auto w = torch::tensor({1.f, 0.f, -1.f, 2.f, 1.f, 0.f}).view({2, 3});
  auto b = torch::tensor({0.5f, -1.f});
  torch::NoGradGuard ng;
  auto x = torch::tensor({1.f, 2.f, 3.f, -1.f, 0.f, 0.5f}).view({2, 3});
  const auto before = ops::packedCacheStats();
  // row 0: 1 - 3 + 0.5 = -1.5, 2 + 2 - 1 = 3; row 1: -1 - 0.5 + 0.5 = -1, -2 + 0 - 1 = -3
  EXPECT_TRUE(torch::equal(ops::linear(x, w, b), torch::tensor({-1.5f, 3.f, -1.f, -3.f}).view({2, 2})));
  if (ops::linearBackend() == ops::LinearBackend::Packed) {
    // One panel of 32 columns (2 real, 30 zero) per input feature.
    EXPECT_EQ(ops::packedCacheStats().entries, before.entries + 1);
    EXPECT_EQ(ops::packedCacheStats().floats, before.floats + 3 * 32);
  }
}

TEST(FastKernels, PackedLinearMatchesReferenceOverShapes) {
  at::set_num_threads(2);
  torch::manual_seed(10);
  // Rows around the 8-row tiles and the 512-row limit, columns around the 32-column panels, one to
  // a thousand input features.
  for (int64_t m : {1, 3, 8, 9, 80, 333, 600})
    for (int64_t n : {3, 31, 32, 33, 100, 768})
      for (int64_t k : {1, 7, 256, 1000}) {
        auto w = torch::randn({n, k}) * 0.05, b = torch::randn({n});
        torch::NoGradGuard ng;
        auto x = torch::randn({m, k});
        EXPECT_LT(relErr(ops::linear(x, w, b), reference(x, w, b)), 1e-5) << m << "x" << k << " -> " << n;
        EXPECT_LT(relErr(ops::linear(x, w, {}), reference(x, w, {})), 1e-5) << m << "x" << k << " -> " << n;
      }
}

TEST(FastKernels, PackedCacheFollowsWritesViewsAndFrees) {
  if (ops::linearBackend() != ops::LinearBackend::Packed) GTEST_SKIP() << "no packed GEMM on this CPU";
  torch::manual_seed(11);
  auto big = torch::randn({768, 256}) * 0.05, bias = torch::randn({768});
  torch::NoGradGuard ng;
  auto x = torch::randn({80, 256});
  // The chunks attention takes of in_proj_weight are new views each call: they find one entry.
  auto y1 = ops::linear(x, big.chunk(3, 0)[1], bias.chunk(3, 0)[1]);
  const auto st = ops::packedCacheStats();
  auto y2 = ops::linear(x, big.chunk(3, 0)[1], bias.chunk(3, 0)[1]);
  EXPECT_TRUE(torch::equal(y1, y2));
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries);
  // A different block of the same storage is a different weight.
  EXPECT_LT(relErr(ops::linear(x, big.chunk(3, 0)[2], {}), reference(x, big.chunk(3, 0)[2], {})), 1e-5);
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries + 1);
  // An in-place write (an optimiser step, a checkpoint load) is seen: the weight is packed again.
  big.mul_(2);
  auto y3 = ops::linear(x, big.chunk(3, 0)[1], bias.chunk(3, 0)[1]);
  EXPECT_LT(relErr(y3, reference(x, big.chunk(3, 0)[1], bias.chunk(3, 0)[1])), 1e-5);
  EXPECT_GT((y3 - y1).abs().max().item<float>(), 0.1f);
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries + 1);
  // A freed weight's packing is no longer counted (nor found: its storage address may be reused).
  big = torch::Tensor();
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries - 1);
}

TEST(FastKernels, InferenceTensorsAndGradientsSkipThePackedCache) {
  torch::manual_seed(12);
  auto w = torch::randn({64, 32}, torch::requires_grad()), b = torch::randn({64});
  auto x = torch::randn({8, 32}, torch::requires_grad());
  const auto st = ops::packedCacheStats();
  auto y = ops::linear(x, w, b);  // grad mode: LibTorch's linear, differentiable
  y.sum().backward();
  EXPECT_TRUE(w.grad().defined());
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries);
  c10::InferenceMode im;
  auto wi = torch::randn({64, 32});  // an inference tensor: no version counter, so not cached
  auto xi = torch::randn({8, 32});
  EXPECT_LT(relErr(ops::linear(xi, wi, {}), reference(xi, wi, {})), 1e-5);
  EXPECT_EQ(ops::packedCacheStats().entries, st.entries);
}

TEST(FastKernels, LinearGeluAndGatedAddEpilogues) {
  at::set_num_threads(2);
  torch::manual_seed(13);
  for (int64_t B : {1, 10})
    for (int64_t n : {48, 256, 1024}) {
      const int64_t L = 8, k = 256;
      auto w = torch::randn({n, k}) * 0.1, b = torch::randn({n});
      torch::NoGradGuard ng;
      auto x = torch::randn({B, L, k});
      auto ref = reference(x, w, b);
      EXPECT_LT(relErr(ops::linearGelu(x, w, b), geluRef(ref)), 2e-5) << B << " " << n;
      auto z = torch::randn({B, L, n});
      // Gate rows: one shared by the batch (a single timestep and scene) or one per sample; a chunk
      // of a wider modulation output (row stride 9n), as the DiT's adaLN hands it over.
      for (int64_t gb : {int64_t(1), B}) {
        auto gate = torch::randn({gb, 9 * n}).chunk(9, 1)[8];
        auto want = z.to(torch::kDouble) + gate.to(torch::kDouble).unsqueeze(1) * ref;
        EXPECT_LT(relErr(ops::linearGatedAdd(x, w, b, z, gate), want), 1e-5) << B << " " << n << " " << gb;
        auto y = torch::randn({B, L, n});
        EXPECT_LT(relErr(ops::gatedAdd(z, gate, y), z + gate.unsqueeze(1) * y), 1e-6);
      }
    }
  // gatedAdd by hand: z + g·y with g = [2, -1]: [1, 1] + [2·3, -1·4] = [7, -3].
  torch::NoGradGuard ng;
  auto r = ops::gatedAdd(torch::ones({1, 1, 2}), torch::tensor({2.f, -1.f}).view({1, 2}),
                         torch::tensor({3.f, 4.f}).view({1, 1, 2}));
  EXPECT_TRUE(torch::equal(r, torch::tensor({7.f, -3.f}).view({1, 1, 2})));
}

TEST(FastKernels, EpiloguesWithGradientsAreLibTorchsOps) {
  torch::manual_seed(14);
  auto w = torch::randn({64, 32}, torch::requires_grad()), b = torch::randn({64});
  auto x = torch::randn({2, 8, 32}), z = torch::randn({2, 8, 64}), g = torch::randn({1, 64});
  auto y = ops::linearGatedAdd(ops::linearGelu(x, torch::eye(32), {}), w, b, z, g);
  auto want = z + g.unsqueeze(1) * torch::nn::functional::linear(at::gelu(x, "tanh"), w, b);
  EXPECT_LT(relErr(y, want), 1e-6);
  y.sum().backward();
  EXPECT_TRUE(w.grad().defined());
}

TEST(FastKernels, NormModulateHandComputedAndMatchesLibTorch) {
  torch::NoGradGuard ng;
  // Row [1, 2, 3, 4]: mean 2.5, variance 1.25 -> (x - 2.5) / sqrt(1.25 + 1e-6) = ±0.447213, ±1.341640;
  // scale 1 doubles it, shift 0.5 moves it: [-2.183280, -0.394427, 1.394427, 3.183280].
  auto x = torch::tensor({1.f, 2.f, 3.f, 4.f}).view({1, 1, 4});
  auto y = ops::normModulate(x, torch::full({1, 4}, 0.5f), torch::ones({1, 4}), 1e-6);
  const float expected[] = {-2.183280f, -0.394427f, 1.394427f, 3.183280f};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(y[0][0][i].item<float>(), expected[i], 2e-6) << i;
  torch::manual_seed(15);
  for (int64_t B : {1, 10})
    for (int64_t C : {32, 256}) {
      auto z = torch::randn({B, 8, C}) * 3 + 1;
      for (int64_t mb : {int64_t(1), B}) {
        auto m = torch::randn({mb, 9 * C}).chunk(9, 1);
        auto want = torch::layer_norm(z.to(torch::kDouble), {C}, {}, {}, 1e-6) *
                        (1 + m[1].to(torch::kDouble).unsqueeze(1)) +
                    m[0].to(torch::kDouble).unsqueeze(1);
        EXPECT_LT(relErr(ops::normModulate(z, m[0], m[1], 1e-6), want), 2e-6) << B << " " << C << " " << mb;
      }
    }
}

TEST(FastKernels, SmallAttentionOverHeadSizesAndKeyCounts) {
  at::set_num_threads(2);
  torch::manual_seed(16);
  c10::InferenceMode im;
  // Head sizes and key counts with their own kernel instances (8, 16, 32 / 8, 16, 64) and others
  // (the general one), keys per sample or shared by the batch; weights checked when captured. 8 and 7
  // queries: whole blocks of the register kernel's rows, and a block with rows left over.
  for (int64_t d : {8, 16, 32, 24})
    for (int64_t Lk : {8, 16, 64, 5, 100})
      for (bool shared : {false, true})
        for (int64_t Lq : {8, 7}) {
          const int64_t B = 3, H = 2;
          auto q = torch::randn({B, Lq, H, d}), k = torch::randn({shared ? 1 : B, H, Lk, d}) * 2;
          auto v = torch::randn({shared ? 1 : B, H, Lk, d});
          ASSERT_TRUE(ops::smallAttentionApplies(q, k, v));
          const double scale = 1.0 / std::sqrt(double(d));
          torch::Tensor p;
          auto o = ops::smallAttention(q, k, v, scale, &p);
          auto qh = q.to(torch::kDouble).transpose(1, 2);
          auto kd = k.to(torch::kDouble).expand({B, -1, -1, -1}), vd = v.to(torch::kDouble).expand({B, -1, -1, -1});
          auto pr = torch::softmax(torch::matmul(qh, kd.transpose(-2, -1)) * scale, -1);
          auto orf = torch::matmul(pr, vd).transpose(1, 2).reshape({B, Lq, H * d});
          EXPECT_LT(relErr(o, orf), 1e-5) << d << " " << Lk << " " << shared << " " << Lq;
          EXPECT_LT(relErr(p, pr), 1e-6) << d << " " << Lk << " " << shared << " " << Lq;
        }
}

// The DiT's denoising step runs through the packed GEMM (its weights are cached once and found again
// at the next step), and the fused step equals the step with every fast path off.
TEST(FastKernels, DitStepUsesTheFastPathsAndMatchesLibTorch) {
  at::set_num_threads(2);
  torch::manual_seed(17);
  auto cfg = loadModelConfig("tiny");
  TbDit dit = randomTinyDit(cfg);
  torch::NoGradGuard ng;
  const int64_t C = cfg.dModel, K = 10;
  DitCondition cond = randomScene(dit, cfg);
  auto rep = cond.repeat(K);
  auto xt = torch::randn({K, cfg.numPoses, 3});
  auto t = torch::full({1}, int64_t(400));
  auto fast = dit->forward(xt, t, rep, nullptr);
  if (ops::linearBackend() == ops::LinearBackend::Packed) {
    const auto st = ops::packedCacheStats();
    EXPECT_GT(st.entries, int64_t(4 * cfg.ditDepth));  // at least each block's MLP and attention linears
    auto again = dit->forward(xt, t, rep, nullptr);
    EXPECT_TRUE(torch::equal(fast, again));
    EXPECT_EQ(ops::packedCacheStats().entries, st.entries);  // found again, not packed anew
  }
  torch::Tensor plain;
  {
    ops::PlainLinearScope scope;
    plain = dit->forward(xt, t, rep, nullptr);
  }
  EXPECT_LT(relErr(fast, plain), 1e-5);
  // The K samples split over the two threads (each runs the whole step on 5) give what one thread
  // running all 10 gives: the same bits with the packed GEMM (its arithmetic is row by row), the same
  // up to rounding with oneDNN or a BLAS (their kernels block differently for 5 and 10 rows).
  const bool packed = ops::linearBackend() == ops::LinearBackend::Packed;
  auto same = [&](const torch::Tensor& a, const torch::Tensor& b) {
    return packed ? torch::equal(a, b) : relErr(a, b) < 1e-6;
  };
  at::set_num_threads(1);
  auto single = dit->forward(xt, t, rep, nullptr);
  at::set_num_threads(2);
  EXPECT_TRUE(same(fast, single));
  // Per-sample conditions (several scenes) are split with their samples.
  DitCondition perSample = cond;
  perSample.ego = torch::randn({K, C});
  auto split = dit->forward(xt, t, perSample.repeat(1), nullptr);
  at::set_num_threads(1);
  auto whole = dit->forward(xt, t, perSample.repeat(1), nullptr);
  at::set_num_threads(2);
  EXPECT_TRUE(same(split, whole));
  EXPECT_GT((split - fast).abs().max().item<float>(), 1e-3f);  // the per-sample condition mattered
}

TEST(FastKernels, ScheduledModulationsEqualTheStepsOwn) {
  // prepareSchedule computes every step's adaLN modulations in one product per block; forward() looks
  // them up by timestep. The step must not change: the same bits with the packed GEMM (row by row),
  // the same to rounding on the other backends.
  at::set_num_threads(2);
  torch::manual_seed(23);
  auto cfg = loadModelConfig("tiny");
  TbDit dit = randomTinyDit(cfg);
  const bool packed = ops::linearBackend() == ops::LinearBackend::Packed;
  // (oneDNN and a BLAS block a 1-row and a 5-row product differently: ~1e-6 after the four blocks.)
  auto same = [&](const torch::Tensor& a, const torch::Tensor& b) {
    return packed ? torch::equal(a, b) : relErr(a, b) < 1e-5;
  };
  const int64_t C = cfg.dModel, K = 10;
  const std::vector<int> ts = {950, 900, 500, 400, 0};
  DitCondition cond = randomScene(dit, cfg);
  auto xt = torch::randn({K, cfg.numPoses, 3});
  auto step = [&](int t, const DitCondition& c) { return dit->forward(xt, torch::full({1}, int64_t(t)), c, nullptr); };
  {
    torch::AutoGradMode grad(true);  // training: nothing is prepared (the adaLN needs its gradients)
    auto g = cond.repeat(K);
    dit->prepareSchedule(g, ts);
    EXPECT_FALSE(g.schedule);
  }
  torch::NoGradGuard ng;
  auto rep = cond.repeat(K);
  auto prepared = rep;
  dit->prepareSchedule(prepared, ts);
  ASSERT_TRUE(prepared.schedule);
  ASSERT_EQ(prepared.schedule->blocks.size(), size_t(cfg.ditDepth));
  EXPECT_EQ(prepared.schedule->blocks[0].sizes(), (std::vector<int64_t>{5, 1, 9 * C}));
  EXPECT_EQ(prepared.schedule->final.sizes(), (std::vector<int64_t>{5, 1, 2 * C}));
  std::vector<torch::Tensor> before;
  for (int t : ts) {
    before.push_back(step(t, prepared));
    EXPECT_TRUE(same(before.back(), step(t, rep))) << "t = " << t;
  }
  EXPECT_GT((before[0] - before[4]).abs().max().item<float>(), 1e-3f);  // the timestep mattered
  // A timestep outside the schedule is computed as without one.
  EXPECT_TRUE(same(step(123, prepared), step(123, rep)));
  // The lookup is real: after the adaLN weights change, the prepared condition still gives the old
  // modulations (it belongs to the plan it was prepared for), a fresh step the new ones.
  dit->blocks[0]->as<DitBlock>()->adaLN_modulation->weight.mul_(2);
  EXPECT_TRUE(torch::equal(step(500, prepared), before[2]));
  EXPECT_GT((step(500, rep) - before[2]).abs().max().item<float>(), 1e-4f);
  dit->blocks[0]->as<DitBlock>()->adaLN_modulation->weight.div_(2);
  // Several scenes (one condition row per sample), split over the two threads with their samples.
  DitCondition perSample = cond;
  perSample.ego = torch::randn({K, C});
  auto psRep = perSample.repeat(1);
  auto psPrepared = psRep;
  dit->prepareSchedule(psPrepared, ts);
  ASSERT_TRUE(psPrepared.schedule);
  EXPECT_EQ(psPrepared.schedule->final.sizes(), (std::vector<int64_t>{5, K, 2 * C}));
  EXPECT_TRUE(same(step(400, psPrepared), step(400, psRep)));
  at::set_num_threads(1);
  auto one = step(400, psPrepared);
  at::set_num_threads(2);
  EXPECT_TRUE(same(step(400, psPrepared), one));
  // repeat() keeps a one-scene schedule (its rows broadcast) and drops one whose rows it multiplies.
  EXPECT_EQ(prepared.repeat(3).schedule, prepared.schedule);
  DitCondition two = cond;
  two.ego = torch::randn({2, C});
  dit->prepareSchedule(two, ts);
  ASSERT_TRUE(two.schedule);
  EXPECT_FALSE(two.repeat(3).schedule);
  // Too many rows for one product: nothing prepared (DDPM's thousand steps run as before).
  std::vector<int> ddpm(1000);
  for (int i = 0; i < 1000; ++i) ddpm[i] = 999 - i;
  auto big = rep;
  dit->prepareSchedule(big, ddpm);
  EXPECT_FALSE(big.schedule);
}

// A ctest run that means a particular GEMM kernel (the one under qemu's Haswell emulation) names it in
// TD_EXPECT_GEMM_ISA, so a run that silently picked another kernel fails here. The attention kernel's
// copy is picked by the same choice, the elementwise kernels' target_clones copies by the same CPU
// features.
TEST(FastKernels, GemmKernelIsTheOneTheRunExpects) {
  const char* expected = std::getenv("TD_EXPECT_GEMM_ISA");
  if (!expected) GTEST_SKIP() << "TD_EXPECT_GEMM_ISA not set";
  EXPECT_STREQ(ops::packedGemmIsa(), expected);
}

// ---- bfloat16 products (ops::MatmulPrecisionScope) ---------------------------------------------------

TEST(FastKernels, Bf16RoundingHandComputed) {
  using ops::detail::bf16Bits;
  using ops::detail::bf16Float;
  EXPECT_EQ(bf16Bits(1.f), 0x3f80);
  EXPECT_EQ(bf16Bits(-2.f), 0xc000);
  // 8 significant bits: 1 + 2^-7 is the next value after 1. Halfway cases go to the even neighbour.
  EXPECT_EQ(bf16Bits(1.f + 1.f / 256), 0x3f80);  // halfway between 0x3f80 and 0x3f81: down to even
  EXPECT_EQ(bf16Bits(1.f + 3.f / 256), 0x3f82);  // halfway between 0x3f81 and 0x3f82: up to even
  EXPECT_EQ(bf16Bits(1.f + 1.f / 512), 0x3f80);  // below halfway
  EXPECT_EQ(bf16Bits(1.f + 3.f / 512), 0x3f81);  // above halfway
  EXPECT_EQ(bf16Float(0x4049), 3.140625f);        // π to 8 bits
  EXPECT_EQ(bf16Bits(3.14159265f), 0x4049);
  EXPECT_EQ(bf16Bits(-1e-39f), 0x8000);  // a denormal: a zero of its sign
  EXPECT_EQ(bf16Bits(3.4e38f), 0x7f80);  // rounds past the largest bf16: infinity
  EXPECT_EQ(bf16Bits(std::numeric_limits<float>::infinity()), 0x7f80);
  float signalling;
  const uint32_t sNaN = 0x7f800001u;
  std::memcpy(&signalling, &sNaN, sizeof signalling);
  EXPECT_EQ(bf16Bits(signalling), 0x7fc0);  // a NaN stays a NaN (quiet), never infinity
}

TEST(FastKernels, Bf16LinearHandComputed) {
  if (ops::linearBackend() != ops::LinearBackend::Packed) GTEST_SKIP() << "no packed GEMM on this CPU";
  // Values bf16 holds exactly give the float result; 1 + 2^-9 is rounded to 1 before the product.
  auto w = torch::tensor({1.f, 0.f, -1.f, 2.f, 1.f, 0.f}).view({2, 3});
  auto b = torch::tensor({0.5f, -1.f});
  torch::NoGradGuard ng;
  auto x = torch::tensor({1.f, 2.f, 3.f, -1.f, 0.f, 1.f + 1.f / 512}).view({2, 3});
  const auto before = ops::packedCacheStats();
  torch::Tensor y;
  {
    ops::MatmulPrecisionScope bf16(ops::MatmulPrecision::Bf16);
    EXPECT_EQ(ops::matmulPrecision(), ops::MatmulPrecision::Bf16);
    y = ops::linear(x, w, b);
  }
  EXPECT_EQ(ops::matmulPrecision(), ops::MatmulPrecision::Fp32);
  // row 0: 1 - 3 + 0.5 = -1.5, 2 + 2 - 1 = 3; row 1: -1 - 1 + 0.5 = -1.5 (not -1.501953), -2 + 0 - 1 = -3
  EXPECT_TRUE(torch::equal(y, torch::tensor({-1.5f, 3.f, -1.5f, -3.f}).view({2, 2}))) << y;
  EXPECT_NEAR(ops::linear(x, w, b)[1][0].item<float>(), -1.5f - 1.f / 512, 1e-7);  // float again
  // A second packing of the same weight, bf16: one panel of 32 columns by 2 pairs of k.
  EXPECT_EQ(ops::packedCacheStats().bf16Values, before.bf16Values + 2 * 64);
}

// Every bf16 kernel the CPU can run (VDPBF16PS, the AVX-512 and the AVX2 emulation) gives the same bits,
// which are the exact products of the rounded inputs summed in float: within float rounding of a float64
// sum of the same rounded values.
TEST(FastKernels, Bf16KernelsAgreeBitwiseAndSumTheRoundedProducts) {
  namespace d = ops::detail;
  if (d::bf16IsaValue() == 0) GTEST_SKIP() << "no packed GEMM on this CPU";
  torch::manual_seed(21);
  for (int64_t n : {33, 100})
    for (int64_t k : {7, 257})
      for (int64_t m : {1, 5, 8, 13, 40}) {
        auto w = torch::randn({n, k}), x = torch::randn({m, k}), bias = torch::randn({n});
        const int64_t kp = d::bf16Pairs(k), panels = d::packedPanels(n);
        std::vector<uint16_t> pw(panels * kp * 64), xb(m * 2 * kp);
        d::packWeightBf16(w.data_ptr<float>(), k, n, k, pw.data());
        d::toBf16Rows(x.data_ptr<float>(), m, k, k, xb.data(), 2 * kp);
        std::vector<torch::Tensor> outs;
        for (int isa = 1; isa <= d::bf16IsaValue(); ++isa) {
          auto c = bias.unsqueeze(0).repeat({m, 1}).contiguous();
          d::packedGemmBf16(xb.data(), m, 2 * kp, pw.data(), kp, n, 0, panels, c.data_ptr<float>(), n, isa);
          outs.push_back(c);
        }
        for (size_t i = 1; i < outs.size(); ++i)
          EXPECT_TRUE(torch::equal(outs[i], outs[0])) << "kernel " << i + 1 << " vs 1 at " << m << "x" << k << "x" << n;
        auto rounded = [](const torch::Tensor& t) { return t.to(torch::kBFloat16).to(torch::kFloat); };
        auto ref = reference(rounded(x), rounded(w), bias);
        EXPECT_LT(relErr(outs.back(), ref), 2e-6) << m << "x" << k << "x" << n;
        EXPECT_GT(relErr(outs.back(), reference(x, w, bias)), 1e-4);  // and it is not the float product
      }
}

// The DiT's step in bf16: deterministic, the same bits split over threads or not, and close to the
// float step (8 significant bits in each product's inputs).
TEST(FastKernels, Bf16DitStepIsDeterministicAndCloseToFloat) {
  if (ops::linearBackend() != ops::LinearBackend::Packed) GTEST_SKIP() << "no packed GEMM on this CPU";
  at::set_num_threads(2);
  torch::manual_seed(23);
  auto cfg = loadModelConfig("tiny");
  TbDit dit = randomTinyDit(cfg);
  torch::NoGradGuard ng;
  const int64_t K = 10;
  auto rep = randomScene(dit, cfg).repeat(K);
  auto xt = torch::randn({K, cfg.numPoses, 3});
  auto t = torch::full({1}, int64_t(400));
  auto fp32 = dit->forward(xt, t, rep, nullptr);
  ops::MatmulPrecisionScope bf16(ops::MatmulPrecision::Bf16);
  auto a = dit->forward(xt, t, rep, nullptr), b = dit->forward(xt, t, rep, nullptr);
  at::set_num_threads(1);
  auto single = dit->forward(xt, t, rep, nullptr);
  at::set_num_threads(2);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_TRUE(torch::equal(a, single));  // the split's workers ran in bf16 too
  const double err = relErr(a, fp32);
  EXPECT_LT(err, 3e-2);
  EXPECT_GT(err, 1e-5);
}
