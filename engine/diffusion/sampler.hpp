// Samplers (DDIM, DDPM ancestral) driving a denoiser callback; K rollouts run as one batch and every
// step is recorded in a StepTrace (x_t and predicted x0, metres, ego frame). Same seed, same numbers.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "engine/diffusion/normalization.hpp"
#include "engine/diffusion/step_trace.hpp"
#include "engine/diffusion/scheduler.hpp"

namespace td::engine::diffusion {

// x_t (normalised) [K, T_f, 3], t [K] int64, step index -> predicted noise [K, T_f, 3].
// The denoiser gets x_t [K, T_f, 3] and the timestep as a [1] tensor shared by all K samples.
using Denoiser = std::function<torch::Tensor(const torch::Tensor& xt, const torch::Tensor& t, int step)>;

struct SampleOptions {
  std::string sampler = "ddim";  // ddim | ddpm
  int steps = 20;                // DDIM steps (ddpm always runs all T steps)
  double eta = 0.0;
  int k = 1;
  uint64_t seed = 0;
  // false: one generator seeded `seed` draws the noise of all K samples at once (the K = 10 draw does
  // not start with the K = 1 draw). true: sample i draws its own noise from a generator seeded by
  // (seed, i), so sample i is the same whatever K is, and a K = 1 plan is sample 0 of a K = 10 plan
  // (the evaluation protocol: one sample per scene, the best of K drawn around it).
  bool perSampleNoise = false;
  double clipSample = 0.0;  // clamp predicted x0 to ±clip (normalised); 0 = off
  // x_T ~ N(0, noiseScale² I): below 1 the samples start nearer the normalised origin and spread less
  // (a sampling temperature; the paper samples at 1). Only the initial draw is scaled.
  double noiseScale = 1.0;
  int numPoses = 8;
  bool recordTrace = true;
  // Resume: start from this x_t (metres, [K, T_f, 3]) at step index `startStep` of the schedule.
  torch::Tensor initial;
  int startStep = 0;
  torch::Device device = torch::kCPU;
};

struct SampleResult {
  torch::Tensor trajectories;  // final x0, metres [K, T_f, 3], on the CPU
  StepTrace trace;
};

// The timesteps sample() visits, in order: the DDIM schedule, or every training step for DDPM. Throws
// for an unknown sampler.
std::vector<int> samplingTimesteps(const NoiseScheduler& sched, const SampleOptions& opt);

SampleResult sample(const NoiseScheduler& sched, const TrajectoryNormalizer& norm,
                    const Denoiser& denoiser, const SampleOptions& opt);

}  // namespace td::engine::diffusion
