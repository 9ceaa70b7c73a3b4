// The model configuration (presets paper / small / tiny in assets/configs/): every size, switch and
// hyper-parameter of TrajDiff, the diffusion, the targets and the losses. Torch-free and JSON-serialisable.
#pragma once
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace td::engine::model {

struct BackboneConfig {
  std::vector<int> channels{64, 128, 256, 512};  // per ResNet stage (ResNet34: 64/128/256/512)
  std::vector<int> blocks{3, 4, 6, 3};           // BasicBlocks per stage (ResNet34: 3/4/6/3)
  int stem = 64;                                 // stem conv width
  int gptLayers = 2, gptHeads = 4;               // Transfuser GPT fusion after each stage
  int imgAnchorH = 8, imgAnchorW = 32;           // image tokens per fusion (avg-pooled to this grid)
  int lidarAnchorH = 8, lidarAnchorW = 8;        // LiDAR tokens per fusion
  double dropout = 0.1;
  int fpnChannels = 64;  // Transfuser FPN width (bev_feature_upscale)
};

// DDPM/DDIM settings (Eqs. 3-5).
struct DiffusionConfig {
  int trainSteps = 1000;                 // T
  std::string schedule = "scaled_linear";  // linear | scaled_linear | cosine
  double betaStart = 1e-4, betaEnd = 0.02;
  int sampleSteps = 20;  // DDIM steps at inference
  double eta = 0.0;      // DDIM eta (0: deterministic)
  double clipSample = 0.0;  // clamp predicted x0 (normalised) to ±clipSample; 0 = off
  // Sampling temperature: x_T ~ N(0, noiseScale² I). 1 is the paper's sampler; below 1 the samples
  // spread less (docs/model.md "Diffusion"). A config file without the key reads 1.
  double noiseScale = 1.0;
  // Training only: (t, ε) pairs drawn per scene for the diffusion loss (Eq. 13), all denoised against
  // the scene's one encoding and averaged. The loss's expectation is Eq. 13's; its variance falls ~1/M
  // for the price of M denoiser passes (the encoder, most of a step, runs once). 1: one draw, the
  // paper's. A config file without the key reads 1.
  int trainNoiseDraws = 1;
};

// Maps metres/radians to the range the noise assumes: x_hat = 2 (x - lo) / (hi - lo) - 1.
struct NormalizationConfig {
  double xLo = -1.2, xHi = 55.7;   // DiffusionDrive's NAVSIM statistics (norm_odo)
  double yLo = -20.0, yHi = 26.0;
  double hLo = -2.0, hHi = 1.9;
};

// Gaussian BEV heatmap target (Eq. 11) and the loss weights (Eqs. 12-14).
struct TargetConfig {
  double gamma = 0.25;        // Γ: sigma_i = Γ · v_i (metres per m/s)
  double sigmaMin = 1.0;      // floor in metres so a stopped car still has a peak
  double constantSigma = 0.0; // > 0: constant-radius mode (Table 4 ablation), sigma = constantSigma
  double focalAlpha = 2.0, focalGamma = 4.0;  // CornerNet
  double wBev = 200.0, wDiff = 10.0;          // ω1, ω2
  // How Eq. 12's per-cell terms are reduced (docs/model.md "Losses"): "sum" (over the grid, as Eq. 12
  // writes, mean over the batch), "mean" (over grid cells and batch), "positives" (summed, divided by
  // the batch's number of positive cells: CornerNet's). A config file without the key reads
  // "positives" (the runs before the choice), the presets set theirs.
  std::string focalReduction = "mean";
};

struct ModelConfig {
  std::string name = "custom";
  std::string variant = "trajdiff";  // trajdiff | ego_mlp
  int camWidth = 1024, camHeight = 256;
  int lidarSize = 256;      // LiDAR histogram H = W
  double lidarRange = 32.0;  // metres, histogram covers [-range, range] in x and y
  int bevSize = 64;         // F_bev is bevSize × bevSize over the same area
  int dModel = 256;         // C
  BackboneConfig backbone;
  int statusDim = 8;        // command one-hot(4), vx, vy, ax, ay

  // Trajectory-oriented BEV encoder.
  int heatmapDownsample = 4;  // N = (H/4)·(W/4) queries
  int heatmapLayers = 2;      // G_H decoder layers
  int heads = 8;
  int ffnMult = 4;
  // TB-DiT.
  int egoBevLayers = 2;      // G_EB layers (cross-attention + MLP)
  int qformerQueries = 64;   // sparse learnable queries of the Q-former
  int qformerLayers = 2;
  int ditDepth = 6;
  int numPoses = 8;          // T_f
  // Ablation switches (Table 2).
  bool useTrajBev = true;       // false: no heatmap branch, TrajBEV = F_bev, diffusion loss only
  bool useEgoBev = true;        // false: no G_EB, ego query = learnable query + F_ego
  bool useBevCrossAttn = true;  // false: no Q-former and no BEV cross-attention in the DiT blocks
  // true: the condition's ego query also carries F_ego directly, Q̂_ego = G_EB(Q_ego, F_traj) + F_ego, so
  // the adaLN condition C = F_t + Q̂_ego (Eq. 7) sees the ego status itself, not only what G_EB's
  // attention keeps of its one key/value token among the H·W + 1 (docs/model.md "Ego status").
  // A config file without the key reads false (checkpoints written before it plan as they did); the
  // presets and configs built in code have it on.
  bool egoStatusCondition = true;

  DiffusionConfig diffusion;
  NormalizationConfig norm;
  TargetConfig target;

  int heatmapQueriesSide() const { return bevSize / heatmapDownsample; }
  double bevCellSize() const { return 2.0 * lidarRange / bevSize; }
  // Throws td::engine::Error with the field at fault when sizes are inconsistent.
  void validate() const;
};

void to_json(nlohmann::json& j, const ModelConfig& c);
void from_json(const nlohmann::json& j, ModelConfig& c);

// Loads a preset by name (paper, small, tiny: assets/configs/NAME.json) or a JSON file path.
ModelConfig loadModelConfig(const std::string& nameOrPath);
// The assets folder: $TD_ASSETS_DIR, else next to the binary's source tree.
std::string assetsDir();

}  // namespace td::engine::model
