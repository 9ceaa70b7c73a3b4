// Transfuser BEV backbone as NAVSIM v1.1 builds it (reference §2): image ResNet + LiDAR ResNet with
// GPT fusion after each stage, FPN, and DiffusionDrive's BEV map F_bev; plus the ego status MLP.
#pragma once
#include <torch/torch.h>

#include "engine/model/attention.hpp"
#include "engine/model/config.hpp"

namespace td::engine::model {

// ResNet BasicBlock (timm names: conv1, bn1, conv2, bn2, downsample.0/1).
class BasicBlockImpl : public torch::nn::Module {
 public:
  BasicBlockImpl(int64_t in, int64_t out, int64_t stride);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  torch::nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

// A ResNet trunk (stem + 4 stages) whose stages are run one at a time by the fusion backbone.
class ResNetImpl : public torch::nn::Module {
 public:
  ResNetImpl(int64_t inChannels, const BackboneConfig& cfg);
  torch::Tensor stem(const torch::Tensor& x);
  torch::Tensor stage(int i, const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr}, layer4{nullptr};
};
TORCH_MODULE(ResNet);

// One GPT block: pre-norm self-attention + ReLU MLP ×4.
class GptBlockImpl : public torch::nn::Module {
 public:
  GptBlockImpl(int64_t dim, int64_t heads, double dropout);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::LayerNorm ln1{nullptr}, ln2{nullptr};
  MultiheadAttention attn{nullptr};
  torch::nn::Linear mlp_fc1{nullptr}, mlp_fc2{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(GptBlock);

// Transfuser GPT fusion of image tokens (avg-pooled) and LiDAR tokens with a learned position embedding.
class GptFusionImpl : public torch::nn::Module {
 public:
  GptFusionImpl(int64_t dim, const BackboneConfig& cfg);
  // Returns the fused image and LiDAR token maps at anchor resolution.
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& img, const torch::Tensor& lidar);
  torch::Tensor pos_emb;
  torch::nn::Dropout drop{nullptr};
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm ln_f{nullptr};
  int64_t imgH, imgW, lidH, lidW;
};
TORCH_MODULE(GptFusion);

struct BackboneOutput {
  torch::Tensor bev;    // F_bev [B, C, bevSize, bevSize], rows = x (forward), cols = y (left)
  torch::Tensor fused;  // LiDAR stage-4 features [B, ch4, h, w]
};

class TransfuserBackboneImpl : public torch::nn::Module {
 public:
  explicit TransfuserBackboneImpl(const ModelConfig& cfg);
  // camera [B, 3, camH, camW] in [0, 1]; lidar [B, 1, L, L] ([x-bin][y-bin]).
  BackboneOutput forward(const torch::Tensor& camera, const torch::Tensor& lidar);

  ModelConfig cfg;
  ResNet image_encoder{nullptr}, lidar_encoder{nullptr};
  torch::nn::ModuleList transformers{nullptr};
  // FPN top-down (Transfuser): c5 1×1, two 3×3 up convs.
  torch::nn::Conv2d c5_conv{nullptr}, up_conv5{nullptr}, up_conv4{nullptr};
  // DiffusionDrive-style BEV map: concat(upsampled key/value tokens, FPN) -> C, ReLU, LN, 3×3 conv.
  torch::nn::Conv2d keyval_conv{nullptr};
  torch::nn::Linear bev_proj{nullptr};
  torch::nn::LayerNorm bev_norm{nullptr};
  torch::nn::Conv2d bev_conv{nullptr};
};
TORCH_MODULE(TransfuserBackbone);

// Ego status MLP: [command one-hot(4), vx, vy, ax, ay] -> F_ego [B, C].
class StatusEncoderImpl : public torch::nn::Module {
 public:
  StatusEncoderImpl(int64_t in, int64_t dim);
  torch::Tensor forward(const torch::Tensor& status);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(StatusEncoder);

}  // namespace td::engine::model
