// Training losses: Gaussian focal loss (Eq. 12, CornerNet α=2, γ=4), diffusion ε-MSE (Eq. 13),
// total ω1·L_bev + ω2·L_diff (Eq. 14), and one forward of the training objective.
#pragma once
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include "engine/diffusion/normalization.hpp"
#include "engine/diffusion/scheduler.hpp"
#include "engine/model/trajdiff.hpp"

namespace td::engine::train {

// How the per-cell focal terms of Eq. 12 are reduced to one number (TargetConfig::focalReduction).
enum class FocalReduction {
  Sum,        // Σ over the grid, as Eq. 12 writes it, then the mean over the batch
  Mean,       // the mean over every cell of the batch (H·W·B terms)
  Positives,  // Σ over grid and batch divided by the number of positive cells (CornerNet)
};
// "sum" | "mean" | "positives"; throws td::engine::Error otherwise.
FocalReduction focalReduction(const std::string& name);

// Eq. 12 on logits [B, 1, H, W] vs target in [0, 1]. Probabilities are clamped to [1e-4, 1 - 1e-4].
// Positives: normalizer > 0 replaces the positive count (data-parallel training: the global count /
// world); the other reductions are per-sample means, so the ranks' mean is the global one by itself.
torch::Tensor gaussianFocalLoss(const torch::Tensor& logits, const torch::Tensor& target,
                                double alpha = 2.0, double gamma = 4.0, double normalizer = 0.0,
                                FocalReduction reduction = FocalReduction::Positives);
// Cells with target == 1 (the focal loss's positives).
double focalPositives(const torch::Tensor& target);

struct TrainBatch {
  model::SceneBatch inputs;
  torch::Tensor trajectory;  // [B, T_f, 3] metres, ego frame (the only supervision)
  torch::Tensor heatmap;     // [B, 1, H, W] Gaussian target (built from the trajectory)
  std::vector<std::string> tokens;  // the scenes, in batch order (collate fills it)
};

struct LossTerms {
  torch::Tensor total, bev, diffusion;  // total = ω1·bev + ω2·diffusion (Eq. 14)
  // The focal loss per positive cell (FocalReduction::Positives) whatever the training reduction, no
  // gradient: the heatmap's quality on one scale across runs (validation logs it).
  torch::Tensor bevPerPositive;
};

// This rank's slice of a data-parallel step: the (t, ε) draws are made for the whole global batch on
// every rank and sliced, and the focal loss is normalised by the global positive count, so that the
// mean over ranks of the per-rank losses (and gradients) equals the single-process loss.
struct LossShard {
  int world = 1;
  int64_t globalBatch = 0;  // samples in the step over all ranks
  int64_t offset = 0;       // this rank's first sample in the global batch
  std::function<double(double)> sumOverRanks;  // plain (non-differentiable) sum of a scalar
};

// Samples t ~ U{0..T-1} and ε ~ N(0, I) from `gen`, noises the normalised target (Eq. 3), predicts ε.
LossTerms trajDiffLoss(model::TrajDiff& net, const diffusion::NoiseScheduler& sched,
                       const diffusion::TrajectoryNormalizer& norm, const TrainBatch& batch,
                       at::Generator& gen, const LossShard* shard = nullptr);

}  // namespace td::engine::train
