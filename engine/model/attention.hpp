// Multi-head attention with optional per-head weight capture (off by default, free when off).
// Parameter names mirror torch.nn.MultiheadAttention (in_proj_weight, in_proj_bias, out_proj.*).
#pragma once
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

namespace td::engine::model {

// One captured attention map: weights [B, heads, Lq, Lk] (softmax rows), detached, on the CPU.
struct AttentionRecord {
  std::string module;  // "heatmap_encoder.cross", "ego_bev.cross", "qformer.cross", "dit.self", "dit.cross"
  int layer = 0;
  int step = -1;  // denoising step index for DiT attentions, -1 for scene-encoder attentions
  torch::Tensor weights;
};

// A sink that collects attention maps during a forward pass. Not thread-safe: one per forward.
class AttentionCapture {
 public:
  std::vector<AttentionRecord> records;
  int currentStep = -1;
  void record(const std::string& module, int layer, const torch::Tensor& w) {
    records.push_back({module, layer, currentStep, w.detach().to(torch::kCPU).clone()});
  }
};

// Carried through every forward; capture == nullptr means nothing is recorded.
struct ForwardContext {
  AttentionCapture* capture = nullptr;
};

struct AttentionOptions {
  AttentionOptions(int64_t dim, int64_t heads) : dim_(dim), heads_(heads) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(int64_t, heads);
  TORCH_ARG(std::string, tag) = "";  // module name used in captures
  TORCH_ARG(int, layer) = 0;
};

class MultiheadAttentionImpl : public torch::nn::Module {
 public:
  explicit MultiheadAttentionImpl(const AttentionOptions& o);
  // Batch-first: query [B, Lq, C], key/value [B, Lk, C] -> [B, Lq, C].
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& key,
                        const torch::Tensor& value, const ForwardContext* ctx = nullptr);
  void reset_parameters();
  // The key/value projections alone, [B, heads, Lk, d]: a caller whose keys do not change between
  // calls (the DiT's Q_BEV across denoising steps and samples) computes them once.
  std::pair<torch::Tensor, torch::Tensor> projectKeyValue(const torch::Tensor& key,
                                                          const torch::Tensor& value);
  // Attention onto projected keys/values; their batch may be 1 (broadcast over the query batch).
  torch::Tensor attendProjected(const torch::Tensor& query, const torch::Tensor& k,
                                const torch::Tensor& v, const ForwardContext* ctx = nullptr);

  AttentionOptions options;
  torch::Tensor in_proj_weight, in_proj_bias;
  torch::nn::Linear out_proj{nullptr};

 private:
  // Attention of projected queries q [B, Lq, C] onto projected keys/values, then the output projection.
  torch::Tensor attend(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                       const ForwardContext* ctx);
};
TORCH_MODULE(MultiheadAttention);

// Mirrors nn.TransformerDecoderLayer (post-norm, ReLU FFN, no dropout): self_attn, multihead_attn,
// linear1, linear2, norm1..3. Used by G_H and the Q-former.
class DecoderLayerImpl : public torch::nn::Module {
 public:
  DecoderLayerImpl(int64_t dim, int64_t heads, int64_t ffn, const std::string& tag, int layer);
  // tgt [B, Lq, C], memory [B, Lk, C] (already with positions added).
  torch::Tensor forward(torch::Tensor tgt, const torch::Tensor& memory, const ForwardContext* ctx);

  MultiheadAttention self_attn{nullptr}, multihead_attn{nullptr};
  torch::nn::Linear linear1{nullptr}, linear2{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr};
};
TORCH_MODULE(DecoderLayer);

}  // namespace td::engine::model
