// The planner service: a loaded TrajDiff (or Ego-MLP) checkpoint that turns one scene's features into
// K trajectories with the full denoising trace, heatmap and attention. Torch-free interface (pimpl),
// so the app, panels and renderers include it without LibTorch.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/diffusion/step_trace.hpp"
#include "engine/model/config.hpp"

namespace td::engine::runtime {

// One scene's model inputs (what the data API's training-safe features give).
struct PlanInput {
  int camWidth = 0, camHeight = 0;
  std::vector<uint8_t> cameraRgb;  // camHeight × camWidth × 3, row-major
  int lidarSize = 0;
  std::vector<float> lidarBev;       // lidarSize × lidarSize, [x-bin][y-bin]
  std::array<float, 8> status{};     // command one-hot(4) (left, forward, right, unknown), vx, vy, ax, ay
};

struct PlanRequest {
  int k = 10;
  int steps = -1;          // DDIM steps; -1: the config's default
  double eta = -1.0;       // -1: the config's default
  uint64_t seed = 0;
  // Each sample draws its noise from its own generator (seed, i): sample i does not depend on K, so
  // a K = 1 plan is sample 0 of a K = 10 plan with the same seed (diffusion::SampleOptions).
  bool perSampleNoise = false;
  std::string sampler = "ddim";  // ddim | ddpm
  double clipSample = -1.0;  // clamp x̂_0 to ±clip (normalised), 0 = off; -1: the config's default
  double noiseScale = -1.0;  // x_T ~ N(0, noiseScale² I) (SampleOptions::noiseScale); -1: the config's
  bool captureAttention = false;
  // "fp32" (default) or "bf16": the backbone as a bf16 copy and every packed-GEMM product with bf16
  // inputs and float sums (VDPBF16PS where the CPU has AVX512_BF16); docs/model.md "Precision". CPU only.
  std::string precision = "fp32";  // one of precisionNames()
  // Resume denoising from step `startStep` with x_t given in metres ([K][T_f][3]); empty: from noise.
  std::vector<float> initialXt;
  int startStep = 0;
};

// A captured attention map, row-major [heads][queries][keys].
struct AttentionMap {
  std::string module;  // heatmap_encoder.cross, ego_bev.cross, qformer.cross, dit.self, dit.cross, …
  int layer = 0, step = -1;
  int heads = 0, queries = 0, keys = 0;
  std::vector<float> weights;
};

struct PlanResult {
  int k = 0, numPoses = 0;
  std::vector<float> trajectories;  // [K][T_f][3] metres, ego frame
  int chosen = 0;                   // index of the medoid of the K samples (the studio's highlighted plan)
  diffusion::StepTrace trace;
  int heatmapSize = 0;              // 0 when the model has no heatmap branch
  std::vector<float> heatmap;       // sigmoid of the predicted heatmap, [x-cell][y-cell]
  std::vector<AttentionMap> attention;
  double encodeMs = 0, denoiseMs = 0;
  const float* trajectory(int i) const { return trajectories.data() + size_t(i) * numPoses * 3; }
};

class Planner {
 public:
  // Loads a TrajDiff checkpoint; device "cpu", "cuda", "cuda:1", …
  static std::unique_ptr<Planner> load(const std::string& checkpointPath, const std::string& device = "cpu");
  // A randomly initialised model of a config (for benchmarks, tests and `trajdiff plan --random`).
  static std::unique_ptr<Planner> fromConfig(const model::ModelConfig& cfg, uint64_t initSeed,
                                             const std::string& device = "cpu");
  ~Planner();

  PlanResult plan(const PlanInput& in, const PlanRequest& req) const;
  const model::ModelConfig& config() const;
  std::string device() const;
  int64_t parameterCount() const;

 private:
  Planner();
  struct Impl;
  std::unique_ptr<Impl> m;
};

// The values PlanRequest::precision takes: "fp32", "bf16".
const std::vector<std::string>& precisionNames();

// Index of the sample with the smallest summed L2 distance (over waypoints) to all others.
int medoidIndex(const std::vector<float>& trajectories, int k, int numPoses);

}  // namespace td::engine::runtime
