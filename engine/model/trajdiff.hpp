// The whole TrajDiff planner (paper Fig. 2): backbone + status MLP -> TrajBEV encoder -> TB-DiT;
// and the Ego-MLP baseline. encode() runs once per plan; denoise() once per DDIM step.
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "engine/model/backbone.hpp"
#include "engine/model/config.hpp"
#include "engine/model/tb_dit.hpp"
#include "engine/model/trajbev.hpp"

namespace td::engine::model {

// Model inputs for B scenes, float32 on the model's device.
struct SceneBatch {
  torch::Tensor camera;  // [B, 3, camH, camW] in [0, 1]
  torch::Tensor lidar;   // [B, 1, L, L] NAVSIM histogram, [x-bin][y-bin]
  torch::Tensor status;  // [B, 8] command one-hot(4), vx, vy, ax, ay
  // Optional F_bev [B, C, H, W] computed before (a frozen backbone's, train --freeze-backbone):
  // encode() then uses it and does not run the backbone on camera and LiDAR.
  torch::Tensor bev;
  SceneBatch to(const torch::Device& d) const;
};

struct SceneEncoding {
  torch::Tensor bev;             // F_bev [B, C, H, W]
  torch::Tensor ego;             // F_ego [B, C]
  torch::Tensor heatmap_logits;  // [B, 1, H, W]; undefined without TrajBEV
  torch::Tensor traj_bev;        // F_traj [B, C, H, W] (= F_bev without TrajBEV)
  DitCondition cond;             // Q̂_ego and Q_BEV for the denoiser
};

class TrajDiffImpl : public torch::nn::Module {
 public:
  explicit TrajDiffImpl(const ModelConfig& cfg);
  SceneEncoding encode(const SceneBatch& in, const ForwardContext* ctx = nullptr);
  // Predicted noise ε_θ(x_t, t, Q̂_ego, Q_BEV); x_t normalised [B, T_f, 3], t [B] int64.
  torch::Tensor denoise(const torch::Tensor& xt, const torch::Tensor& t, const DitCondition& cond,
                        const ForwardContext* ctx = nullptr);

  ModelConfig cfg;
  TransfuserBackbone backbone{nullptr};
  StatusEncoder status_encoding{nullptr};
  TrajBevEncoder trajbev{nullptr};  // null when cfg.useTrajBev is false
  TbDit dit{nullptr};

 private:
  // bf16 inference (ops::MatmulPrecision::Bf16, no gradients, CPU): encode() runs the backbone, the bulk
  // of a plan's arithmetic, as a bfloat16 copy of it, every op in bf16 (oneDNN's bf16 convolutions on
  // an AVX512_BF16 CPU), its F_bev back in float for the rest. The copy is not a registered module (no
  // state_dict entry); it is made on first use and its values copied again once the float weights or
  // statistics change (their version counters), or at every call for weights made in inference mode.
  TransfuserBackbone& bf16Backbone();
  TransfuserBackbone backboneBf16_{nullptr};
  std::vector<uint32_t> backboneBf16Versions_;
  bool backboneBf16Tracked_ = false;
};
TORCH_MODULE(TrajDiff);

// Ego-MLP baseline (ego status only, no sensors): status -> 8 poses in metres.
class EgoMlpImpl : public torch::nn::Module {
 public:
  explicit EgoMlpImpl(const ModelConfig& cfg);
  torch::Tensor forward(const torch::Tensor& status);  // [B, 8] -> [B, T_f, 3]
  ModelConfig cfg;
  torch::nn::Linear fc1{nullptr}, fc2{nullptr}, fc3{nullptr};
};
TORCH_MODULE(EgoMlp);

// Parameter count per top-level child module (and "total").
std::map<std::string, int64_t> parameterBreakdown(const torch::nn::Module& m);

}  // namespace td::engine::model
