// Trajectory-oriented BEV encoder (paper §3.1): heatmap queries + G_H over Concat(F_bev, F_ego)
// (Eq. 1), upsampling decoder D_H to 1-channel heatmap logits, channel fusion G_fuse (Eq. 2).
#pragma once
#include <torch/torch.h>

#include "engine/model/attention.hpp"
#include "engine/model/config.hpp"

namespace td::engine::model {

struct TrajBevOutput {
  torch::Tensor heatmap_logits;  // [B, 1, H, W] (pre-sigmoid)
  torch::Tensor traj_bev;        // F_traj [B, C, H, W]
};

class TrajBevEncoderImpl : public torch::nn::Module {
 public:
  explicit TrajBevEncoderImpl(const ModelConfig& cfg);
  // bev [B, C, H, W], ego [B, C].
  TrajBevOutput forward(const torch::Tensor& bev, const torch::Tensor& ego, const ForwardContext* ctx);

  ModelConfig cfg;
  torch::Tensor heatmap_queries;  // Q_heatmap [N, C], N = H·W/16
  torch::Tensor kv_pos;           // learned positions of the H·W BEV tokens + the ego token
  torch::nn::ModuleList layers{nullptr};  // G_H
  // D_H: ×2 up, 3×3 conv, ×2 up, 3×3 conv, 1×1 conv to one channel.
  torch::nn::Conv2d up1_conv{nullptr}, up2_conv{nullptr}, out_conv{nullptr};
  // G_fuse: 3×3 conv on Concat(F_bev, sigmoid(heatmap)), ReLU, 1×1 conv.
  torch::nn::Conv2d fuse_conv1{nullptr}, fuse_conv2{nullptr};
};
TORCH_MODULE(TrajBevEncoder);

}  // namespace td::engine::model
