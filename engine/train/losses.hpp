// Training losses: Gaussian focal loss (Eq. 12, CornerNet α=2, γ=4), diffusion ε-MSE (Eq. 13),
// total ω1·L_bev + ω2·L_diff (Eq. 14), and one forward of the training objective.
#pragma once
#include <torch/torch.h>

#include "engine/diffusion/normalization.hpp"
#include "engine/diffusion/scheduler.hpp"
#include "engine/model/trajdiff.hpp"

namespace td::engine::train {

// Eq. 12 on logits [B, 1, H, W] vs target in [0, 1]; normalised by the number of positives (cells
// with target == 1), summed over the batch. Probabilities are clamped to [1e-4, 1 - 1e-4].
torch::Tensor gaussianFocalLoss(const torch::Tensor& logits, const torch::Tensor& target,
                                double alpha = 2.0, double gamma = 4.0);

struct TrainBatch {
  model::SceneBatch inputs;
  torch::Tensor trajectory;  // [B, T_f, 3] metres, ego frame (the only supervision)
  torch::Tensor heatmap;     // [B, 1, H, W] Gaussian target (built from the trajectory)
};

struct LossTerms {
  torch::Tensor total, bev, diffusion;
};

// Samples t ~ U{0..T-1} and ε ~ N(0, I) from `gen`, noises the normalised target (Eq. 3), predicts ε.
LossTerms trajDiffLoss(model::TrajDiff& net, const diffusion::NoiseScheduler& sched,
                       const diffusion::TrajectoryNormalizer& norm, const TrainBatch& batch,
                       at::Generator& gen);

}  // namespace td::engine::train
