// TrajDiff assembly and the Ego-MLP baseline.
#include "engine/model/trajdiff.hpp"

#include "engine/model/fast_ops.hpp"

namespace td::engine::model {

SceneBatch SceneBatch::to(const torch::Device& d) const {
  return {camera.to(d), lidar.to(d), status.to(d), bev.defined() ? bev.to(d) : torch::Tensor()};
}

TrajDiffImpl::TrajDiffImpl(const ModelConfig& c) : cfg(c) {
  cfg.validate();
  backbone = register_module("backbone", TransfuserBackbone(cfg));
  status_encoding = register_module("status_encoding", StatusEncoder(cfg.statusDim, cfg.dModel));
  if (cfg.useTrajBev) trajbev = register_module("trajbev", TrajBevEncoder(cfg));
  dit = register_module("dit", TbDit(cfg));
}

SceneEncoding TrajDiffImpl::encode(const SceneBatch& in, const ForwardContext* ctx) {
  TORCH_CHECK(in.status.dim() == 2 && in.status.size(1) == cfg.statusDim,
              "status must be [B, ", cfg.statusDim, "], got ", in.status.sizes());
  SceneEncoding e;
  const bool bf16 = ops::matmulPrecision() == ops::MatmulPrecision::Bf16 && !torch::GradMode::is_enabled() &&
                    in.camera.device().is_cpu();
  if (in.bev.defined()) {
    e.bev = in.bev;
  } else if (bf16) {
    e.bev = bf16Backbone()(in.camera.to(torch::kBFloat16), in.lidar.to(torch::kBFloat16)).bev.to(torch::kFloat);
  } else {
    e.bev = backbone(in.camera, in.lidar).bev;
  }
  e.ego = status_encoding(in.status);
  if (trajbev) {
    auto tb = trajbev(e.bev, e.ego, ctx);
    e.heatmap_logits = tb.heatmap_logits;
    e.traj_bev = tb.traj_bev;
  } else {
    e.traj_bev = e.bev;
  }
  e.cond = dit->condition(e.traj_bev, e.ego, ctx);
  return e;
}

TransfuserBackbone& TrajDiffImpl::bf16Backbone() {
  // Weights made in inference mode have no version counter: then the values are copied at every call.
  std::vector<uint32_t> versions;
  bool tracked = true;
  for (const auto& list : {backbone->parameters(), backbone->buffers()})
    for (const auto& t : list) {
      if (t.is_inference())
        tracked = false;
      else
        versions.push_back(t._version());
    }
  if (tracked && backboneBf16_ && backboneBf16Tracked_ && versions == backboneBf16Versions_) return backboneBf16_;
  torch::NoGradGuard ng;
  if (!backboneBf16_) {
    backboneBf16_ = TransfuserBackbone(backbone->cfg);
    backboneBf16_->eval();
    backboneBf16_->to(torch::kBFloat16);
  }
  const auto params = backbone->named_parameters(), buffers = backbone->named_buffers();
  for (auto& p : backboneBf16_->named_parameters()) p.value().copy_(params[p.key()]);
  for (auto& b : backboneBf16_->named_buffers()) b.value().copy_(buffers[b.key()]);
  backboneBf16Tracked_ = tracked;
  backboneBf16Versions_ = std::move(versions);
  return backboneBf16_;
}

torch::Tensor TrajDiffImpl::denoise(const torch::Tensor& xt, const torch::Tensor& t,
                                    const DitCondition& cond, const ForwardContext* ctx) {
  return dit(xt, t, cond, ctx);
}

EgoMlpImpl::EgoMlpImpl(const ModelConfig& c) : cfg(c) {
  fc1 = register_module("fc1", torch::nn::Linear(cfg.statusDim, cfg.dModel));
  fc2 = register_module("fc2", torch::nn::Linear(cfg.dModel, cfg.dModel));
  fc3 = register_module("fc3", torch::nn::Linear(cfg.dModel, cfg.numPoses * 3));
}

torch::Tensor EgoMlpImpl::forward(const torch::Tensor& s) {
  return fc3(torch::relu(fc2(torch::relu(fc1(s))))).view({s.size(0), cfg.numPoses, 3});
}

std::map<std::string, int64_t> parameterBreakdown(const torch::nn::Module& m) {
  std::map<std::string, int64_t> out;
  int64_t total = 0;
  for (const auto& p : m.named_parameters(true)) {
    const std::string& k = p.key();
    auto dot = k.find('.');
    std::string top = dot == std::string::npos ? k : k.substr(0, dot);
    // One level deeper for the DiT and backbone, so the breakdown says where the weights are.
    if ((top == "dit" || top == "backbone") && dot != std::string::npos) {
      auto d2 = k.find('.', dot + 1);
      top = k.substr(0, d2);
    }
    out[top] += p.value().numel();
    total += p.value().numel();
  }
  out["total"] = total;
  return out;
}

}  // namespace td::engine::model
