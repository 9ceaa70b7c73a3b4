// Transfuser backbone: two ResNets, GPT fusion after each stage, FPN, F_bev; ego status MLP.
#include "engine/model/backbone.hpp"

#include "engine/model/batch_norm.hpp"
#include "engine/model/fast_ops.hpp"

namespace td::engine::model {
namespace F = torch::nn::functional;

BasicBlockImpl::BasicBlockImpl(int64_t in, int64_t out, int64_t stride) {
  conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3)
                                                         .stride(stride).padding(1).bias(false)));
  bn1 = register_module("bn1", torch::nn::BatchNorm2d(out));
  conv2 = register_module(
      "conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
  bn2 = register_module("bn2", torch::nn::BatchNorm2d(out));
  if (stride != 1 || in != out) {
    downsample = register_module(
        "downsample",
        torch::nn::Sequential(
            torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1).stride(stride).bias(false)),
            torch::nn::BatchNorm2d(out)));
  }
}

torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  // relu(bn2(conv2(relu(bn1(conv1(x))))) + shortcut), each norm with its ReLU and residual in one pass at
  // inference (batchNormAct).
  auto y = batchNormAct(*bn1, conv1(x), true);
  if (!downsample) return batchNormAct(*bn2, conv2(y), true, x);
  // downsample.0 (1x1 conv) then downsample.1 (batch norm), called one by one so the norm can sync.
  auto sc = downsample->ptr(0)->as<torch::nn::Conv2dImpl>()->forward(x);
  return batchNormAct(*bn2, conv2(y), true, sc, downsample->ptr(1)->as<torch::nn::BatchNorm2dImpl>());
}

ResNetImpl::ResNetImpl(int64_t inChannels, const BackboneConfig& cfg) {
  conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(inChannels, cfg.stem, 7)
                                                         .stride(2).padding(3).bias(false)));
  bn1 = register_module("bn1", torch::nn::BatchNorm2d(cfg.stem));
  int64_t in = cfg.stem;
  torch::nn::Sequential* layers[4] = {&layer1, &layer2, &layer3, &layer4};
  for (int s = 0; s < 4; ++s) {
    torch::nn::Sequential seq;
    for (int b = 0; b < cfg.blocks[s]; ++b) {
      seq->push_back(BasicBlock(in, cfg.channels[s], (b == 0 && s > 0) ? 2 : 1));
      in = cfg.channels[s];
    }
    *layers[s] = register_module("layer" + std::to_string(s + 1), seq);
  }
}

torch::Tensor ResNetImpl::stem(const torch::Tensor& x) {
  return ops::maxPool2d(batchNormAct(*bn1, conv1(x), true), 3, 2, 1);
}

torch::Tensor ResNetImpl::stage(int i, const torch::Tensor& x) {
  switch (i) {
    case 0: return layer1->forward(x);
    case 1: return layer2->forward(x);
    case 2: return layer3->forward(x);
    default: return layer4->forward(x);
  }
}

GptBlockImpl::GptBlockImpl(int64_t dim, int64_t heads, double dropout) {
  ln1 = register_module("ln1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  ln2 = register_module("ln2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  attn = register_module("attn", MultiheadAttention(AttentionOptions(dim, heads).tag("backbone.gpt")));
  mlp_fc1 = register_module("mlp_fc1", torch::nn::Linear(dim, 4 * dim));
  mlp_fc2 = register_module("mlp_fc2", torch::nn::Linear(4 * dim, dim));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

torch::Tensor GptBlockImpl::forward(const torch::Tensor& x) {
  auto h = ops::layerNorm(ln1, x);
  auto y = x + drop(attn(h, h, h));
  return y + drop(ops::linear(mlp_fc2, torch::relu(ops::linear(mlp_fc1, ops::layerNorm(ln2, y)))));
}

GptFusionImpl::GptFusionImpl(int64_t dim, const BackboneConfig& cfg)
    : imgH(cfg.imgAnchorH), imgW(cfg.imgAnchorW), lidH(cfg.lidarAnchorH), lidW(cfg.lidarAnchorW) {
  pos_emb = register_parameter("pos_emb", torch::zeros({1, imgH * imgW + lidH * lidW, dim}));
  drop = register_module("drop", torch::nn::Dropout(cfg.dropout));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < cfg.gptLayers; ++i) blocks->push_back(GptBlock(dim, cfg.gptHeads, cfg.dropout));
  ln_f = register_module("ln_f", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
}

std::pair<torch::Tensor, torch::Tensor> GptFusionImpl::forward(const torch::Tensor& img,
                                                               const torch::Tensor& lidar) {
  const int64_t B = img.size(0), C = img.size(1);
  auto ti = img.flatten(2).transpose(1, 2);    // [B, imgH*imgW, C]
  auto tl = lidar.flatten(2).transpose(1, 2);  // [B, lidH*lidW, C]
  auto x = drop(torch::cat({ti, tl}, 1) + pos_emb);
  for (auto& b : *blocks) x = b->as<GptBlock>()->forward(x);
  x = ops::layerNorm(ln_f, x);
  auto oi = x.narrow(1, 0, imgH * imgW).transpose(1, 2).reshape({B, C, imgH, imgW});
  auto ol = x.narrow(1, imgH * imgW, lidH * lidW).transpose(1, 2).reshape({B, C, lidH, lidW});
  return {oi, ol};
}

TransfuserBackboneImpl::TransfuserBackboneImpl(const ModelConfig& c) : cfg(c) {
  const auto& b = cfg.backbone;
  image_encoder = register_module("image_encoder", ResNet(3, b));
  lidar_encoder = register_module("lidar_encoder", ResNet(1, b));
  transformers = register_module("transformers", torch::nn::ModuleList());
  for (int s = 0; s < 4; ++s) transformers->push_back(GptFusion(b.channels[s], b));
  const int64_t c4 = b.channels[3], fpn = b.fpnChannels, C = cfg.dModel;
  c5_conv = register_module("c5_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(c4, fpn, 1)));
  up_conv5 = register_module("up_conv5", torch::nn::Conv2d(torch::nn::Conv2dOptions(fpn, fpn, 3).padding(1)));
  up_conv4 = register_module("up_conv4", torch::nn::Conv2d(torch::nn::Conv2dOptions(fpn, fpn, 3).padding(1)));
  keyval_conv = register_module("keyval_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(c4, C, 1)));
  bev_proj = register_module("bev_proj", torch::nn::Linear(C + fpn, C));
  bev_norm = register_module("bev_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  bev_conv = register_module("bev_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(C, C, 3).padding(1)));
}

static torch::Tensor resize(const torch::Tensor& x, int64_t h, int64_t w) {
  if (x.size(2) == h && x.size(3) == w) return x;
  const auto o = F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w}).mode(torch::kBilinear).align_corners(false);
  // bf16 (the bf16 backbone at inference): interpolated in float and rounded once; LibTorch 1.13's bf16
  // CPU kernel is slow (the paper backbone's 11 resizes: 18.3 ms in bf16, 7.2 ms so, plus the conversions).
  if (x.scalar_type() == torch::kBFloat16 && x.device().is_cpu() && !torch::GradMode::is_enabled())
    return F::interpolate(x.to(torch::kFloat), o).to(torch::kBFloat16);
  return F::interpolate(x, o);
}

BackboneOutput TransfuserBackboneImpl::forward(const torch::Tensor& camera, const torch::Tensor& lidar) {
  TORCH_CHECK(camera.dim() == 4 && camera.size(1) == 3 && camera.size(2) == cfg.camHeight &&
                  camera.size(3) == cfg.camWidth,
              "camera must be [B, 3, ", cfg.camHeight, ", ", cfg.camWidth, "], got ", camera.sizes());
  TORCH_CHECK(lidar.dim() == 4 && lidar.size(1) == 1 && lidar.size(2) == cfg.lidarSize &&
                  lidar.size(3) == cfg.lidarSize,
              "lidar must be [B, 1, ", cfg.lidarSize, ", ", cfg.lidarSize, "], got ", lidar.sizes());
  TORCH_CHECK(camera.size(0) == lidar.size(0), "camera and lidar batch sizes differ");
  const auto& b = cfg.backbone;
  auto xi = image_encoder->stem(camera);
  auto xl = lidar_encoder->stem(lidar);
  for (int s = 0; s < 4; ++s) {
    xi = image_encoder->stage(s, xi);
    xl = lidar_encoder->stage(s, xl);
    auto pi = F::adaptive_avg_pool2d(xi, F::AdaptiveAvgPool2dFuncOptions({b.imgAnchorH, b.imgAnchorW}));
    auto pl = F::adaptive_avg_pool2d(xl, F::AdaptiveAvgPool2dFuncOptions({b.lidarAnchorH, b.lidarAnchorW}));
    auto fused = transformers[s]->as<GptFusion>()->forward(pi, pl);
    xi = xi + resize(fused.first, xi.size(2), xi.size(3));
    xl = xl + resize(fused.second, xl.size(2), xl.size(3));
  }
  // FPN on the fused LiDAR stage-4 map (Transfuser's top_down).
  auto p5 = torch::relu(c5_conv(xl));
  auto p4 = torch::relu(up_conv5(resize(p5, 2 * p5.size(2), 2 * p5.size(3))));
  auto p3 = torch::relu(up_conv4(resize(p4, cfg.bevSize, cfg.bevSize)));
  auto kv = resize(keyval_conv(xl), cfg.bevSize, cfg.bevSize);
  auto cat = torch::cat({kv, p3}, 1).permute({0, 2, 3, 1});  // [B, H, W, C+fpn]
  auto bev = ops::layerNorm(bev_norm, torch::relu(ops::linear(bev_proj, cat))).permute({0, 3, 1, 2});
  return {bev_conv(bev), xl};
}

StatusEncoderImpl::StatusEncoderImpl(int64_t in, int64_t dim) {
  fc1 = register_module("fc1", torch::nn::Linear(in, dim));
  fc2 = register_module("fc2", torch::nn::Linear(dim, dim));
}

torch::Tensor StatusEncoderImpl::forward(const torch::Tensor& s) { return fc2(torch::relu(fc1(s))); }

}  // namespace td::engine::model
