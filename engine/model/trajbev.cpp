// TrajBEV: heatmap queries attend over BEV + ego tokens, decode to a heatmap, fuse with F_bev.
#include "engine/model/trajbev.hpp"

#include <cmath>

namespace td::engine::model {
namespace F = torch::nn::functional;

TrajBevEncoderImpl::TrajBevEncoderImpl(const ModelConfig& c) : cfg(c) {
  const int64_t C = cfg.dModel, n = cfg.heatmapQueriesSide(), HW = int64_t(cfg.bevSize) * cfg.bevSize;
  heatmap_queries = register_parameter("heatmap_queries", torch::randn({n * n, C}) * 0.02);
  kv_pos = register_parameter("kv_pos", torch::randn({HW + 1, C}) * 0.02);
  layers = register_module("layers", torch::nn::ModuleList());
  for (int i = 0; i < cfg.heatmapLayers; ++i)
    layers->push_back(DecoderLayer(C, cfg.heads, C * cfg.ffnMult, "heatmap_encoder", i));
  up1_conv = register_module("up1_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(C, C / 2, 3).padding(1)));
  up2_conv = register_module("up2_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(C / 2, C / 4, 3).padding(1)));
  out_conv = register_module("out_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(C / 4, 1, 1)));
  {
    // CenterNet prior: start every cell at p = 0.1 so the focal loss does not explode at step 0.
    torch::NoGradGuard ng;
    out_conv->bias.fill_(-std::log((1 - 0.1) / 0.1));
  }
  fuse_conv1 = register_module("fuse_conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(C + 1, C, 3).padding(1)));
  fuse_conv2 = register_module("fuse_conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(C, C, 1)));
}

TrajBevOutput TrajBevEncoderImpl::forward(const torch::Tensor& bev, const torch::Tensor& ego,
                                          const ForwardContext* ctx) {
  const int64_t B = bev.size(0), C = bev.size(1), H = bev.size(2), W = bev.size(3);
  const int64_t n = cfg.heatmapQueriesSide();
  // Eq. 1: keys/values = Concat(F_bev, F_ego) with learned positions.
  auto kv = torch::cat({bev.flatten(2).transpose(1, 2), ego.unsqueeze(1)}, 1) + kv_pos;
  auto q = heatmap_queries.unsqueeze(0).expand({B, -1, -1});
  for (auto& l : *layers) q = l->as<DecoderLayer>()->forward(q, kv, ctx);
  // D_H: queries back onto their (H/4 × W/4) grid, upsample ×4 to the BEV grid.
  auto up = [](const torch::Tensor& x) {
    return F::interpolate(x, F::InterpolateFuncOptions()
                                 .scale_factor(std::vector<double>{2.0, 2.0})
                                 .mode(torch::kBilinear)
                                 .align_corners(false));
  };
  auto x = q.transpose(1, 2).reshape({B, C, n, n});
  x = torch::relu(up1_conv(up(x)));
  x = torch::relu(up2_conv(up(x)));
  if (x.size(2) != H || x.size(3) != W)
    x = F::interpolate(x, F::InterpolateFuncOptions().size(std::vector<int64_t>{H, W}).mode(torch::kBilinear).align_corners(false));
  auto logits = out_conv(x);
  // Eq. 2: F_traj = G_fuse(Concat(F_bev, F_heatmap)).
  auto fused = fuse_conv2(torch::relu(fuse_conv1(torch::cat({bev, torch::sigmoid(logits)}, 1))));
  return {logits, fused};
}

}  // namespace td::engine::model
