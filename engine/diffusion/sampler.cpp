// DDIM / DDPM sampling loops. Noise is drawn on the CPU from a generator seeded per plan and moved to
// the device, so the same seed gives the same trajectories on every device.
#include "engine/diffusion/sampler.hpp"

#include <ATen/CPUGeneratorImpl.h>

#include <cstring>

#include "engine/core/error.hpp"

namespace td::engine::diffusion {

TrajectoryNormalizer::TrajectoryNormalizer(const model::NormalizationConfig& n) {
  m_lo = torch::tensor({float(n.xLo), float(n.yLo), float(n.hLo)});
  m_scale = torch::tensor({float((n.xHi - n.xLo) / 2), float((n.yHi - n.yLo) / 2),
                           float((n.hHi - n.hLo) / 2)});
}

torch::Tensor TrajectoryNormalizer::normalize(const torch::Tensor& x) const {
  TORCH_CHECK(x.size(-1) == 3, "trajectory last dim must be 3 (x, y, heading), got ", x.sizes());
  return (x - m_lo.to(x.device())) / m_scale.to(x.device()) - 1.0;
}

torch::Tensor TrajectoryNormalizer::denormalize(const torch::Tensor& x) const {
  TORCH_CHECK(x.size(-1) == 3, "trajectory last dim must be 3 (x, y, heading), got ", x.sizes());
  return (x + 1.0) * m_scale.to(x.device()) + m_lo.to(x.device());
}

namespace {
void append(std::vector<float>& dst, const torch::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  const size_t n = dst.size();
  dst.resize(n + c.numel());
  std::memcpy(dst.data() + n, c.data_ptr<float>(), c.numel() * sizeof(float));
}
// Sample i's generator seed under SampleOptions::perSampleNoise: splitmix64 of (seed, i), so the
// streams of neighbouring samples and seeds are unrelated.
uint64_t sampleSeed(uint64_t seed, int i) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (uint64_t(i) + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
}  // namespace

std::vector<int> samplingTimesteps(const NoiseScheduler& sched, const SampleOptions& opt) {
  if (opt.sampler != "ddim" && opt.sampler != "ddpm")
    throw Error("sampler: unknown sampler '" + opt.sampler + "' (ddim or ddpm)");
  if (opt.sampler == "ddim") return sched.ddimTimesteps(opt.steps);
  std::vector<int> ts;
  for (int t = sched.trainSteps() - 1; t >= 0; --t) ts.push_back(t);
  return ts;
}

SampleResult sample(const NoiseScheduler& sched, const TrajectoryNormalizer& norm,
                    const Denoiser& denoiser, const SampleOptions& opt) {
  if (opt.k < 1) throw Error("sampler: K must be >= 1");
  if (!(opt.noiseScale > 0)) throw Error("sampler: noise scale must be > 0");
  if (opt.clipSample < 0) throw Error("sampler: clip must be >= 0 (0 = off)");
  const std::vector<int> ts = samplingTimesteps(sched, opt);
  const int S = static_cast<int>(ts.size());
  if (opt.startStep < 0 || opt.startStep >= S)
    throw Error("sampler: start step " + std::to_string(opt.startStep) + " outside [0, " +
                std::to_string(S) + ")");
  auto gen = at::detail::createCPUGenerator(opt.seed);
  std::vector<at::Generator> sampleGens;
  if (opt.perSampleNoise)
    for (int i = 0; i < opt.k; ++i) sampleGens.push_back(at::detail::createCPUGenerator(sampleSeed(opt.seed, i)));
  auto noise = [&]() {
    if (!opt.perSampleNoise) return at::randn({opt.k, opt.numPoses, 3}, gen).to(opt.device);
    std::vector<torch::Tensor> rows;
    for (auto& g : sampleGens) rows.push_back(at::randn({1, opt.numPoses, 3}, g));
    return torch::cat(rows, 0).to(opt.device);
  };

  torch::Tensor x;
  if (opt.initial.defined()) {
    TORCH_CHECK(opt.initial.dim() == 3 && opt.initial.size(0) == opt.k &&
                    opt.initial.size(1) == opt.numPoses && opt.initial.size(2) == 3,
                "sampler: initial x_t must be [K, T_f, 3]");
    x = norm.normalize(opt.initial.to(opt.device, torch::kFloat32));
    (void)noise();  // the draw a fresh run spends on x_T
    for (int s = 0; s < opt.startStep; ++s)  // keep the noise stream aligned with a fresh run
      if (opt.eta > 0 || opt.sampler == "ddpm") (void)noise();
  } else {
    x = noise();
    if (opt.noiseScale != 1.0) x = x * opt.noiseScale;
  }
  SampleResult r;
  StepTrace& tr = r.trace;
  tr.numSamples = opt.k;
  tr.numPoses = opt.numPoses;
  tr.numSteps = S - opt.startStep;
  if (opt.recordTrace) append(tr.xt, norm.denormalize(x));
  for (int s = opt.startStep; s < S; ++s) {
    const int t = ts[s];
    const int prev = s + 1 < S ? ts[s + 1] : -1;
    // One timestep for the whole batch: [1], broadcast by the denoiser (its adaLN runs once, not K times).
    auto tvec = torch::full({1}, int64_t(t), torch::TensorOptions().dtype(torch::kLong).device(opt.device));
    auto eps = denoiser(x, tvec, s);
    auto x0 = sched.predictX0(x, eps, t);
    if (opt.clipSample > 0) x0 = x0.clamp(-opt.clipSample, opt.clipSample);
    if (opt.sampler == "ddim") {
      auto c = sched.ddimCoefficients(t, prev, opt.eta);
      torch::Tensor z;
      if (c.sigma > 0) z = noise();
      x = sched.ddimStep(x0, eps, c, z);
    } else {
      torch::Tensor z = t > 0 ? noise() : torch::zeros_like(x);
      x = sched.ddpmStep(x, eps, t, z);
    }
    tr.timesteps.push_back(t);
    if (opt.recordTrace) {
      append(tr.x0, norm.denormalize(x0));
      append(tr.xt, norm.denormalize(x));
    }
  }
  r.trajectories = norm.denormalize(x).to(torch::kCPU);
  return r;
}

}  // namespace td::engine::diffusion
