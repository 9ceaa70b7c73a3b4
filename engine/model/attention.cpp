// Scaled dot-product multi-head attention (softmax(QK^T/sqrt(d)) V) with capture hooks.
#include "engine/model/attention.hpp"

#include <cmath>

#include "engine/model/fast_ops.hpp"

namespace td::engine::model {

namespace {
// Up to this many multiply-adds per (batch, head), attention is computed by broadcasting (Lq·Lk·d).
constexpr int64_t kSmallAttention = 4096;
}  // namespace

MultiheadAttentionImpl::MultiheadAttentionImpl(const AttentionOptions& o) : options(o) {
  TORCH_CHECK(o.dim() % o.heads() == 0, "attention dim ", o.dim(), " not divisible by heads ",
              o.heads());
  in_proj_weight = register_parameter("in_proj_weight", torch::empty({3 * o.dim(), o.dim()}));
  in_proj_bias = register_parameter("in_proj_bias", torch::empty({3 * o.dim()}));
  out_proj = register_module("out_proj", torch::nn::Linear(o.dim(), o.dim()));
  reset_parameters();
}

void MultiheadAttentionImpl::reset_parameters() {
  torch::NoGradGuard ng;
  torch::nn::init::xavier_uniform_(in_proj_weight);
  in_proj_bias.zero_();
  out_proj->bias.zero_();
}

torch::Tensor MultiheadAttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& key,
                                              const torch::Tensor& value,
                                              const ForwardContext* ctx) {
  TORCH_CHECK(query.dim() == 3 && key.dim() == 3 && value.dim() == 3,
              "attention ", options.tag(), ": expected [B, L, C] inputs, got query ",
              query.sizes(), " key ", key.sizes());
  const int64_t B = query.size(0), Lk = key.size(1), C = options.dim();
  const int64_t H = options.heads(), d = C / H;
  TORCH_CHECK(query.size(2) == C && key.size(2) == C && value.size(2) == C && key.size(0) == B &&
                  value.size(0) == B && value.size(1) == Lk,
              "attention ", options.tag(), ": shape mismatch, query ", query.sizes(), " key ",
              key.sizes(), " value ", value.sizes(), " (dim ", C, ")");
  if (query.is_same(key) && key.is_same(value)) {
    // Self-attention: one product for Q, K and V (in_proj_weight is their concatenation).
    auto qkv = ops::linear(query, in_proj_weight, in_proj_bias).chunk(3, -1);
    return attend(qkv[0], qkv[1].view({B, Lk, H, d}).transpose(1, 2),
                  qkv[2].view({B, Lk, H, d}).transpose(1, 2), ctx);
  }
  auto kv = projectKeyValue(key, value);
  return attendProjected(query, kv.first, kv.second, ctx);
}

std::pair<torch::Tensor, torch::Tensor> MultiheadAttentionImpl::projectKeyValue(
    const torch::Tensor& key, const torch::Tensor& value) {
  const int64_t B = key.size(0), Lk = key.size(1), C = options.dim();
  const int64_t H = options.heads(), d = C / H;
  auto w = in_proj_weight.chunk(3, 0);
  auto b = in_proj_bias.chunk(3, 0);
  auto k = ops::linear(key, w[1], b[1]).view({B, Lk, H, d}).transpose(1, 2);
  auto v = ops::linear(value, w[2], b[2]).view({B, Lk, H, d}).transpose(1, 2);
  return {k, v};
}

torch::Tensor MultiheadAttentionImpl::attendProjected(const torch::Tensor& query, const torch::Tensor& k,
                                                      const torch::Tensor& v, const ForwardContext* ctx) {
  const int64_t B = query.size(0), C = options.dim();
  const int64_t H = options.heads(), d = C / H;
  TORCH_CHECK(query.dim() == 3 && query.size(2) == C && k.dim() == 4 && k.size(1) == H && k.size(3) == d &&
                  (k.size(0) == B || k.size(0) == 1),
              "attention ", options.tag(), ": projected keys ", k.sizes(), " do not fit query ", query.sizes());
  auto w = in_proj_weight.chunk(3, 0);
  auto b = in_proj_bias.chunk(3, 0);
  return attend(ops::linear(query, w[0], b[0]), k, v, ctx);
}

torch::Tensor MultiheadAttentionImpl::attend(const torch::Tensor& q, const torch::Tensor& k,
                                             const torch::Tensor& v, const ForwardContext* ctx) {
  const int64_t B = q.size(0), Lq = q.size(1), C = options.dim();
  const int64_t H = options.heads(), d = C / H;
  const int64_t Lk = k.size(2);
  const double scale = 1.0 / std::sqrt(double(d));
  const bool capture = ctx && ctx->capture;
  torch::Tensor attn, out;
  auto q4 = q.view({B, Lq, H, d});
  const bool sharedKeys = k.size(0) == 1 && B > 1;
  if (ops::smallAttentionApplies(q4, k, v)) {
    // Inference on short key sets (the DiT's self-attention, its cross-attention onto the cached Q_BEV
    // keys, the Q-former's self-attention): one fused pass per head.
    out = ops::smallAttention(q4, k, v, scale, capture ? &attn : nullptr);
  } else if (ops::longAttentionApplies(q4, k, v)) {
    // Inference on long key sets (TrajBEV's G_H onto the BEV cells, the Q-former, the GPT fusion): the
    // packed GEMM with a fused softmax, split over the threads by head and query rows.
    out = ops::longAttention(q4, k, v, scale, capture ? &attn : nullptr);
  } else if (sharedKeys) {
    // Keys shared by the whole batch (one scene's cached Q_BEV keys, K samples): fold the batch into the
    // query length, so each head is one [B·Lq, d] x [d, Lk] product instead of B small ones.
    auto qf = q4.permute({2, 0, 1, 3}).reshape({1, H, B * Lq, d});
    auto a = torch::softmax(torch::matmul(qf, k.transpose(-2, -1)) * scale, -1);  // [1, H, B·Lq, Lk]
    out = torch::matmul(a, v).view({H, B, Lq, d}).permute({1, 2, 0, 3}).reshape({B, Lq, C});
    if (capture) attn = a.view({H, B, Lq, Lk}).transpose(0, 1);
  } else if (Lq * Lk * d <= kSmallAttention) {
    // Short sequences (the DiT's 8 waypoint tokens): broadcast-multiply and sum. Two vectorised kernels
    // instead of B·H tiny matrix products, whose per-call cost dominates at these sizes.
    auto qh = q4.transpose(1, 2);  // [B, H, Lq, d]
    attn = torch::softmax((qh.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * scale, -1);  // [B, H, Lq, Lk]
    out = (attn.unsqueeze(-1) * v.unsqueeze(2)).sum(3).transpose(1, 2).reshape({B, Lq, C});
  } else {
    auto qh = q4.transpose(1, 2);
    attn = torch::softmax(torch::matmul(qh, k.transpose(-2, -1)) * scale, -1);
    out = torch::matmul(attn, v).transpose(1, 2).reshape({B, Lq, C});
  }
  if (capture) ctx->capture->record(options.tag(), options.layer(), attn);
  return ops::linear(out, out_proj->weight, out_proj->bias);
}

DecoderLayerImpl::DecoderLayerImpl(int64_t dim, int64_t heads, int64_t ffn, const std::string& tag,
                                   int layer) {
  self_attn = register_module(
      "self_attn", MultiheadAttention(AttentionOptions(dim, heads).tag(tag + ".self").layer(layer)));
  multihead_attn = register_module(
      "multihead_attn",
      MultiheadAttention(AttentionOptions(dim, heads).tag(tag + ".cross").layer(layer)));
  linear1 = register_module("linear1", torch::nn::Linear(dim, ffn));
  linear2 = register_module("linear2", torch::nn::Linear(ffn, dim));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  norm3 = register_module("norm3", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
}

torch::Tensor DecoderLayerImpl::forward(torch::Tensor x, const torch::Tensor& memory,
                                        const ForwardContext* ctx) {
  x = norm1(x + self_attn(x, x, x, ctx));
  x = norm2(x + multihead_attn(x, memory, memory, ctx));
  x = norm3(x + ops::linear(linear2, torch::relu(ops::linear(linear1, x))));
  return x;
}

}  // namespace td::engine::model
