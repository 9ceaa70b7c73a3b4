// The inference fast paths (engine/model/fast_ops.*) against hand-computed values and LibTorch's own ops.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "engine/model/attention.hpp"
#include "engine/model/fast_ops.hpp"

using namespace td::engine::model;

namespace {
// Max |a - b| relative to the largest |b| (matrix products: rounding grows with the sums).
double relErr(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / std::max(1.0, b.abs().max().item<double>());
}
torch::Tensor reference(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  auto y = torch::matmul(x.to(torch::kDouble), w.to(torch::kDouble).t());
  if (b.defined()) y = y + b.to(torch::kDouble);
  return y;
}
}  // namespace

TEST(FastOps, LinearHandComputed) {
  c10::InferenceMode im;
  // x = [[1, 2, 3], [-1, 0, 0.5]], w = [[1, 0, -1], [2, 1, 0]], b = [0.5, -1]
  auto x = torch::tensor({1.f, 2.f, 3.f, -1.f, 0.f, 0.5f}).view({2, 3});
  auto w = torch::tensor({1.f, 0.f, -1.f, 2.f, 1.f, 0.f}).view({2, 3});
  auto b = torch::tensor({0.5f, -1.f});
  auto y = ops::linear(x, w, b);
  // row 0: 1 - 3 + 0.5 = -1.5, 2 + 2 - 1 = 3; row 1: -1 - 0.5 + 0.5 = -1, -2 + 0 - 1 = -3
  EXPECT_TRUE(torch::equal(y, torch::tensor({-1.5f, 3.f, -1.f, -3.f}).view({2, 2})));
  EXPECT_TRUE(torch::equal(ops::linear(x, w, torch::Tensor()), torch::tensor({-2.f, 4.f, -1.5f, -2.f}).view({2, 2})));
}

TEST(FastOps, LinearMatchesLibTorchOverShapes) {
  at::set_num_threads(2);  // the split over threads is what is under test
  torch::manual_seed(0);
  c10::InferenceMode im;
  for (int64_t m : {1, 8, 80, 333})
    for (int64_t n : {3, 100, 256, 768, 2304})
      for (int64_t k : {3, 256, 1024}) {
        auto x = torch::randn({m, k}), w = torch::randn({n, k}) * 0.05, b = torch::randn({n});
        auto ref = reference(x, w, b);
        EXPECT_LT(relErr(ops::linear(x, w, b).to(torch::kDouble), ref), 1e-5) << m << "x" << k << " -> " << n;
        EXPECT_LT(relErr(ops::linear(x, w, torch::Tensor()).to(torch::kDouble), reference(x, w, {})), 1e-5)
            << m << "x" << k << " -> " << n << " no bias";
      }
}

TEST(FastOps, LinearOnViewsAndBatches) {
  at::set_num_threads(2);
  torch::manual_seed(1);
  c10::InferenceMode im;
  // [B, L, C] input; a weight that is a row block of a larger matrix (attention's in_proj chunks); an
  // input that is a column block (a chunk of a fused QKV output: row stride 3C).
  auto x = torch::randn({10, 8, 256});
  auto big = torch::randn({768, 256}) * 0.05, bias = torch::randn({768});
  auto w = big.chunk(3, 0)[1], b = bias.chunk(3, 0)[1];
  auto y = ops::linear(x, w, b);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{10, 8, 256}));
  EXPECT_LT(relErr(y.to(torch::kDouble), reference(x, w, b)), 1e-5);
  auto xs = torch::randn({80, 768}).chunk(3, 1)[2];
  ASSERT_FALSE(xs.is_contiguous());
  EXPECT_LT(relErr(ops::linear(xs, w, b).to(torch::kDouble), reference(xs, w, b)), 1e-5);
  // An expanded input (row stride 0, as a learnable query broadcast over the batch).
  auto xe = torch::randn({1, 1, 256}).expand({5, 1, 256});
  EXPECT_LT(relErr(ops::linear(xe, w, b).to(torch::kDouble), reference(xe, w, b)), 1e-5);
  // The same inputs twice give the same bits (plans are bit-reproducible).
  EXPECT_TRUE(torch::equal(ops::linear(x, w, b), ops::linear(x, w, b)));
}

TEST(FastOps, GradModeAndScopeTakeLibTorchsPath) {
  torch::manual_seed(2);
  auto x = torch::randn({80, 256}, torch::requires_grad());
  torch::nn::Linear l(256, 768);
  auto y = ops::linear(l, x);  // grad mode on: LibTorch's linear, differentiable
  EXPECT_TRUE(torch::equal(y, torch::nn::functional::linear(x, l->weight, l->bias)));
  y.sum().backward();
  ASSERT_TRUE(x.grad().defined());
  EXPECT_LT(relErr(x.grad().to(torch::kDouble), l->weight.sum(0).to(torch::kDouble).expand({80, 256})), 1e-5);
  c10::InferenceMode im;
  ops::PlainLinearScope plain;
  auto xi = torch::randn({80, 256});
  EXPECT_TRUE(torch::equal(ops::linear(l, xi), torch::nn::functional::linear(xi, l->weight, l->bias)));
}

TEST(FastOps, SplitPolicy) {
  at::set_num_threads(2);
  EXPECT_FALSE(ops::splitsLinear(80, 3, 256));  // too few output columns for two threads
  EXPECT_TRUE(ops::splitsLinear(80, 2304, 256));
  EXPECT_FALSE(ops::splitsLinear(8, 64, 64));  // tiny: the fork/join would cost more than the product
  at::set_num_threads(1);
  EXPECT_FALSE(ops::splitsLinear(80, 2304, 256));  // one thread: nothing to split over
  at::set_num_threads(2);
}

TEST(FastOps, GeluTanhHandComputedAndMatchesLibTorch) {
  c10::InferenceMode im;
  // 0.5·x·(1 + tanh(√(2/π)(x + 0.044715x³))): x = 1 -> 0.5(1 + tanh(0.833540)) = 0.841192;
  // x = -1 -> -0.158808; x = 0 -> 0; x = 3 -> 2.996363.
  auto x = torch::tensor({0.f, 1.f, -1.f, 3.f});
  auto y = ops::geluTanh(x);
  const float expected[] = {0.f, 0.841192f, -0.158808f, 2.996363f};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(y[i].item<float>(), expected[i], 2e-6) << i;
  auto r = torch::linspace(-12, 12, 100001);
  EXPECT_LT((ops::geluTanh(r) - at::gelu(r, "tanh")).abs().max().item<float>(), 2e-6);
}

namespace {
// softmax(q kᵀ scale) v in double, the general way: q [B, Lq, H, d], k/v [Bk, H, Lk, d].
std::pair<torch::Tensor, torch::Tensor> attentionReference(const torch::Tensor& q, const torch::Tensor& k,
                                                           const torch::Tensor& v, double scale) {
  auto qh = q.to(torch::kDouble).transpose(1, 2);  // [B, H, Lq, d]
  auto kd = k.to(torch::kDouble).expand({q.size(0), -1, -1, -1}), vd = v.to(torch::kDouble).expand({q.size(0), -1, -1, -1});
  auto p = torch::softmax(torch::matmul(qh, kd.transpose(-2, -1)) * scale, -1);
  auto o = torch::matmul(p, vd).transpose(1, 2).reshape({q.size(0), q.size(1), -1});
  return {o, p};
}
}  // namespace

TEST(FastOps, SmallAndLongAttentionHandComputed) {
  c10::InferenceMode im;
  // One head, d = 1, scale 1: q = 1 onto keys 0 and ln 3 -> weights 1/4, 3/4; values 4, 8 -> 7. Through
  // the fused short-key pass and the long-key path alike.
  auto q = torch::ones({1, 1, 1, 1});
  auto k = torch::tensor({0.f, float(std::log(3.0))}).view({1, 1, 2, 1});
  auto v = torch::tensor({4.f, 8.f}).view({1, 1, 2, 1});
  ASSERT_TRUE(ops::smallAttentionApplies(q, k, v));
  ASSERT_TRUE(ops::longAttentionApplies(q, k, v));
  for (bool longKeys : {false, true}) {
    SCOPED_TRACE(longKeys ? "longAttention" : "smallAttention");
    torch::Tensor p;
    auto o = longKeys ? ops::longAttention(q, k, v, 1.0, &p) : ops::smallAttention(q, k, v, 1.0, &p);
    EXPECT_NEAR(o.item<float>(), 7.f, 1e-6);
    EXPECT_NEAR(p[0][0][0][0].item<float>(), 0.25f, 1e-7);
    EXPECT_NEAR(p[0][0][0][1].item<float>(), 0.75f, 1e-7);
  }
}

TEST(FastOps, SmallAttentionMatchesGeneralPath) {
  at::set_num_threads(2);
  torch::manual_seed(3);
  c10::InferenceMode im;
  const double scale = 1.0 / std::sqrt(32.0);
  // The DiT's self-attention at K = 10: q is a chunk of a fused QKV output (row stride 3C); keys per sample.
  auto qkv = torch::randn({10, 8, 3 * 256});
  auto ch = qkv.chunk(3, -1);
  auto q = ch[0].view({10, 8, 8, 32});
  auto k = ch[1].view({10, 8, 8, 32}).transpose(1, 2), v = ch[2].view({10, 8, 8, 32}).transpose(1, 2);
  torch::Tensor p;
  auto o = ops::smallAttention(q, k, v, scale, &p);
  auto ref = attentionReference(q, k, v, scale);
  EXPECT_LT((o.to(torch::kDouble) - ref.first).abs().max().item<double>(), 1e-5);
  EXPECT_LT((p.to(torch::kDouble) - ref.second).abs().max().item<double>(), 1e-6);
  // Cross-attention onto one scene's 64 cached keys, shared by the 10 samples.
  auto q2 = torch::randn({10, 8, 8, 32});
  auto k2 = torch::randn({1, 8, 64, 32}), v2 = torch::randn({1, 8, 64, 32});
  auto o2 = ops::smallAttention(q2, k2, v2, scale);
  auto ref2 = attentionReference(q2, k2, v2, scale);
  EXPECT_LT((o2.to(torch::kDouble) - ref2.first).abs().max().item<double>(), 1e-5);
  // Too many keys for the fused pass, or a recorded gradient: the general path.
  EXPECT_FALSE(ops::smallAttentionApplies(q2, torch::randn({1, 8, 4097, 32}), torch::randn({1, 8, 4097, 32})));
}

TEST(FastOps, LongAttentionMatchesReferenceOverShapes) {
  at::set_num_threads(2);
  torch::manual_seed(5);
  c10::InferenceMode im;
  struct Case {
    int64_t B, Bk, Lq, H, Lk, d;
  };
  // TrajBEV's G_H (query rows over three 32-row blocks, 4097 keys: 129 panels, the last one key wide);
  // keys shared by the batch; head sizes that fill half a panel, one and a half, four; one key; one query.
  for (const Case c : {Case{1, 1, 70, 8, 4097, 32}, Case{3, 1, 33, 2, 65, 16}, Case{2, 2, 5, 3, 40, 48},
                       Case{1, 1, 40, 4, 320, 128}, Case{2, 2, 7, 2, 1, 8}, Case{1, 1, 1, 1, 3, 4}}) {
    SCOPED_TRACE("B " + std::to_string(c.B) + " Lq " + std::to_string(c.Lq) + " H " + std::to_string(c.H) +
                 " Lk " + std::to_string(c.Lk) + " d " + std::to_string(c.d));
    const double scale = 1.0 / std::sqrt(double(c.d));
    // q as the first chunk of a fused QKV output (row stride 3·H·d); k, v as [B, H, Lk, d] views of [B, Lk, C].
    auto qkv = torch::randn({c.B, c.Lq, 3 * c.H * c.d});
    auto q = qkv.chunk(3, -1)[0].view({c.B, c.Lq, c.H, c.d});
    auto kv = torch::randn({c.Bk, c.Lk, 2 * c.H * c.d}).chunk(2, -1);
    auto k = kv[0].view({c.Bk, c.Lk, c.H, c.d}).transpose(1, 2), v = kv[1].view({c.Bk, c.Lk, c.H, c.d}).transpose(1, 2);
    ASSERT_TRUE(ops::longAttentionApplies(q, k, v));
    torch::Tensor p;
    auto o = ops::longAttention(q, k, v, scale, &p);
    auto ref = attentionReference(q, k, v, scale);
    ASSERT_EQ(o.sizes(), ref.first.sizes());
    ASSERT_EQ(p.sizes(), ref.second.sizes());
    EXPECT_LT((o.to(torch::kDouble) - ref.first).abs().max().item<double>(), 2e-5);
    EXPECT_LT((p.to(torch::kDouble) - ref.second).abs().max().item<double>(), 1e-6);
    // Without probs: the same output.
    EXPECT_TRUE(torch::equal(ops::longAttention(q, k, v, scale), o));
  }
}

TEST(FastOps, LongAttentionIsWhatTheModulesRunOnLongKeySets) {
  at::set_num_threads(2);
  torch::manual_seed(6);
  // A G_H-like cross-attention onto 300 keys: the module's inference output (the long-key path) against
  // its own LibTorch path (gradients on).
  MultiheadAttention attn(AttentionOptions(64, 4));
  auto q = torch::randn({2, 20, 64}), mem = torch::randn({2, 300, 64});
  auto ref = attn(q, mem, mem).detach();
  torch::NoGradGuard ng;
  auto kv = attn->projectKeyValue(mem, mem);
  EXPECT_FALSE(ops::smallAttentionApplies(q.view({2, 20, 4, 16}), kv.first, kv.second));  // 300 x 16 keys
  EXPECT_TRUE(ops::longAttentionApplies(q.view({2, 20, 4, 16}), kv.first, kv.second));
  auto fast = attn(q, mem, mem);
  EXPECT_LT((fast - ref).abs().max().item<double>(), 1e-5);
}

TEST(FastOps, SmallAttentionNotUsedWithGradients) {
  auto q = torch::randn({2, 8, 8, 32}), k = torch::randn({2, 8, 8, 32}), v = torch::randn({2, 8, 8, 32});
  EXPECT_FALSE(ops::smallAttentionApplies(q, k, v));  // grad mode on
  torch::NoGradGuard ng;
  EXPECT_TRUE(ops::smallAttentionApplies(q, k, v));
}

TEST(FastOps, MaxPoolHandComputedAndMatchesLibTorch) {
  namespace F = torch::nn::functional;
  c10::InferenceMode im;
  // 3x3 / 2 with padding 1 on a 4x4 ramp: windows rows {0,1},{1,2,3} x the same columns -> 5 7 / 13 15.
  auto x = torch::arange(16, torch::kFloat).view({1, 1, 4, 4});
  auto y = ops::maxPool2d(x, 3, 2, 1);
  ASSERT_EQ(y.sizes(), (std::vector<int64_t>{1, 1, 2, 2}));
  EXPECT_EQ(y.flatten()[0].item<float>(), 5.f);
  EXPECT_EQ(y.flatten()[1].item<float>(), 7.f);
  EXPECT_EQ(y.flatten()[2].item<float>(), 13.f);
  EXPECT_EQ(y.flatten()[3].item<float>(), 15.f);
  // Odd and even sizes, other kernels and strides, negative values (padding is not a zero): bit-equal.
  torch::manual_seed(8);
  for (auto [k, s, p] : {std::tuple<int64_t, int64_t, int64_t>{3, 2, 1}, {2, 2, 0}, {3, 1, 1}, {5, 3, 2}}) {
    auto a = torch::randn({2, 5, 13, 20}) - 3.0;
    auto ref = F::max_pool2d(a, F::MaxPool2dFuncOptions(k).stride(s).padding(p));
    EXPECT_TRUE(torch::equal(ops::maxPool2d(a, k, s, p), ref)) << "k " << k << " s " << s << " p " << p;
  }
  // NaN wins its windows, as in LibTorch.
  auto n = torch::zeros({1, 1, 4, 4});
  n[0][0][0][0] = std::nanf("");  // in the first window only (rows and columns {0, 1})
  auto yn = ops::maxPool2d(n, 3, 2, 1);
  EXPECT_TRUE(std::isnan(yn[0][0][0][0].item<float>()));
  EXPECT_EQ(yn[0][0][0][1].item<float>(), 0.f);
  EXPECT_EQ(yn[0][0][1][0].item<float>(), 0.f);
  EXPECT_EQ(yn[0][0][1][1].item<float>(), 0.f);
  EXPECT_TRUE(torch::equal(yn.isnan(), F::max_pool2d(n, F::MaxPool2dFuncOptions(3).stride(2).padding(1)).isnan()));
}

TEST(FastOps, Bf16MaxPoolAndLayerNorm) {
  namespace F = torch::nn::functional;
  c10::InferenceMode im;
  torch::manual_seed(9);
  // Max pooling of bf16 planes: bit-equal to LibTorch's bf16 kernel (the maximum is one of the inputs).
  auto a = torch::randn({1, 4, 17, 30}).to(torch::kBFloat16);
  auto ref = F::max_pool2d(a, F::MaxPool2dFuncOptions(3).stride(2).padding(1));
  auto y = ops::maxPool2d(a, 3, 2, 1);
  ASSERT_EQ(y.scalar_type(), torch::kBFloat16);
  EXPECT_TRUE(torch::equal(y, ref));
  // Layer norm of bf16 rows in float, rounded once: within one bf16 rounding (2^-8 relative) of the float
  // norm of the same inputs; float inputs take the module itself.
  torch::nn::LayerNorm ln(torch::nn::LayerNormOptions({64}));
  {
    torch::NoGradGuard ng;
    ln->weight.copy_(torch::randn({64}));
    ln->bias.copy_(torch::randn({64}));
  }
  auto x = torch::randn({3, 5, 64}) * 4 + 1;
  auto xb = x.to(torch::kBFloat16);
  auto full = ln(xb.to(torch::kFloat));  // the float norm of the rounded inputs
  torch::nn::LayerNorm lnb(torch::nn::LayerNormOptions({64}));
  lnb->weight = ln->weight.to(torch::kBFloat16);
  lnb->bias = ln->bias.to(torch::kBFloat16);
  auto yb = ops::layerNorm(lnb, xb);
  ASSERT_EQ(yb.scalar_type(), torch::kBFloat16);
  // (the bf16 copy's weights are themselves rounded: compare with the norm under those weights)
  auto expect = torch::layer_norm(xb.to(torch::kFloat), {64}, lnb->weight.to(torch::kFloat), lnb->bias.to(torch::kFloat), 1e-5);
  EXPECT_TRUE(torch::equal(yb, expect.to(torch::kBFloat16)));
  EXPECT_LT((yb.to(torch::kFloat) - full).abs().max().item<double>(), 0.05 * full.abs().max().item<double>());
  EXPECT_TRUE(torch::equal(ops::layerNorm(ln, x), ln(x)));
}
