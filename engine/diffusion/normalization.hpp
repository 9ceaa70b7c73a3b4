// Trajectory normalisation: (x, y, heading) in metres/radians <-> the [-1, 1] range the noise assumes
// (x_hat = 2 (x - lo) / (hi - lo) - 1 per channel; docs/model.md). Stored in every checkpoint.
#pragma once
#include <torch/torch.h>

#include "engine/model/config.hpp"

namespace td::engine::diffusion {

class TrajectoryNormalizer {
 public:
  explicit TrajectoryNormalizer(const model::NormalizationConfig& n);
  torch::Tensor normalize(const torch::Tensor& traj) const;    // [..., 3] metres -> normalised
  torch::Tensor denormalize(const torch::Tensor& traj) const;  // normalised -> metres
 private:
  torch::Tensor m_lo, m_scale;  // x_hat = (x - lo) / scale - 1, scale = (hi - lo) / 2
};

}  // namespace td::engine::diffusion
