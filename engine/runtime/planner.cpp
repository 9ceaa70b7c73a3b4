// Planner: scene encoder once per plan, then the sampler with K rollouts as one batch.
#include "engine/runtime/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include "engine/core/error.hpp"
#include "engine/diffusion/sampler.hpp"
#include "engine/model/fast_ops.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"

namespace td::engine::runtime {

struct Planner::Impl {
  model::ModelConfig cfg;
  model::TrajDiff net{nullptr};
  model::EgoMlp mlp{nullptr};
  torch::Device device{torch::kCPU};
  std::unique_ptr<diffusion::NoiseScheduler> sched;
  std::unique_ptr<diffusion::TrajectoryNormalizer> norm;
  mutable std::mutex mutex;  // one plan at a time per loaded model

  void build(const model::ModelConfig& c, const std::string& dev) {
    cfg = c;
    try {
      device = torch::Device(dev);
    } catch (const c10::Error&) {
      throw Error("unknown device '" + dev + "' (cpu, cuda, cuda:N)");
    }
    if (device.is_cuda() && !torch::cuda::is_available())
      throw Error("device '" + dev + "' requested but this LibTorch has no CUDA or no GPU is visible");
    if (cfg.variant == "ego_mlp") {
      mlp = model::EgoMlp(cfg);
      mlp->to(device);
      mlp->eval();
    } else {
      net = model::TrajDiff(cfg);
      net->to(device);
      net->eval();
    }
    sched = std::make_unique<diffusion::NoiseScheduler>(cfg.diffusion);
    norm = std::make_unique<diffusion::TrajectoryNormalizer>(cfg.norm);
  }
  torch::nn::Module& module() {
    return net ? static_cast<torch::nn::Module&>(*net) : static_cast<torch::nn::Module&>(*mlp);
  }
};

Planner::Planner() : m(std::make_unique<Impl>()) {}
Planner::~Planner() = default;

std::unique_ptr<Planner> Planner::load(const std::string& path, const std::string& device) {
  auto info = readCheckpointInfo(path);
  std::unique_ptr<Planner> p(new Planner());
  p->m->build(info.config, "cpu");
  loadCheckpointWeights(path, p->m->module());
  if (device != "cpu") p->m->build(info.config, device), loadCheckpointWeights(path, p->m->module());
  return p;
}

std::unique_ptr<Planner> Planner::fromConfig(const model::ModelConfig& cfg, uint64_t initSeed,
                                             const std::string& device) {
  torch::manual_seed(initSeed);
  std::unique_ptr<Planner> p(new Planner());
  p->m->build(cfg, device);
  return p;
}

const model::ModelConfig& Planner::config() const { return m->cfg; }
std::string Planner::device() const { return m->device.str(); }
int64_t Planner::parameterCount() const {
  int64_t n = 0;
  for (const auto& t : m->module().parameters()) n += t.numel();
  return n;
}

int medoidIndex(const std::vector<float>& tr, int k, int T) {
  int best = 0;
  double bestSum = std::numeric_limits<double>::infinity();
  for (int a = 0; a < k; ++a) {
    double sum = 0;
    for (int b = 0; b < k; ++b)
      for (int i = 0; i < T; ++i) {
        const float* pa = &tr[(size_t(a) * T + i) * 3];
        const float* pb = &tr[(size_t(b) * T + i) * 3];
        sum += std::hypot(pa[0] - pb[0], pa[1] - pb[1]);
      }
    if (sum < bestSum) bestSum = sum, best = a;
  }
  return best;
}

namespace {
std::vector<float> toVector(const torch::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}
double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

const std::vector<std::string>& precisionNames() {
  static const std::vector<std::string> names{"fp32", "bf16"};
  return names;
}

PlanResult Planner::plan(const PlanInput& in, const PlanRequest& req) const {
  std::lock_guard<std::mutex> lock(m->mutex);
  const auto& cfg = m->cfg;
  if (in.camWidth != cfg.camWidth || in.camHeight != cfg.camHeight ||
      in.cameraRgb.size() != size_t(in.camWidth) * in.camHeight * 3)
    throw Error("plan: camera must be " + std::to_string(cfg.camWidth) + "x" + std::to_string(cfg.camHeight) +
                " RGB for this model, got " + std::to_string(in.camWidth) + "x" + std::to_string(in.camHeight) +
                " with " + std::to_string(in.cameraRgb.size()) + " bytes");
  if (in.lidarSize != cfg.lidarSize || in.lidarBev.size() != size_t(in.lidarSize) * in.lidarSize)
    throw Error("plan: LiDAR histogram must be " + std::to_string(cfg.lidarSize) + "x" +
                std::to_string(cfg.lidarSize) + " for this model, got " + std::to_string(in.lidarSize));
  if (req.k < 1 || req.k > 1024) throw Error("plan: K must be in [1, 1024]");
  const auto dev = m->device;
  const auto& names = precisionNames();
  if (std::find(names.begin(), names.end(), req.precision) == names.end())
    throw Error("plan: unknown precision '" + req.precision + "' (fp32 or bf16)");
  if (req.precision == "bf16" && !dev.is_cpu())
    throw Error("plan: precision bf16 runs on the CPU's packed GEMM; on " + dev.str() + " use fp32");
  if (req.precision == "bf16" && model::ops::linearBackend() != model::ops::LinearBackend::Packed)
    throw Error("plan: precision bf16 needs the packed GEMM (a CPU with AVX2 or AVX-512, TD_LINEAR unset); "
                "`trajdiff info` shows the inference path");
  c10::InferenceMode guard;
  auto cam = torch::from_blob(const_cast<uint8_t*>(in.cameraRgb.data()), {1, in.camHeight, in.camWidth, 3},
                              torch::kUInt8)
                 .permute({0, 3, 1, 2})
                 .to(torch::kFloat32)
                 .div(255.0);
  auto lidar = torch::from_blob(const_cast<float*>(in.lidarBev.data()), {1, 1, in.lidarSize, in.lidarSize},
                                torch::kFloat32).clone();
  auto status = torch::from_blob(const_cast<float*>(in.status.data()), {1, 8}, torch::kFloat32).clone();

  PlanResult r;
  r.numPoses = cfg.numPoses;
  if (m->mlp) {  // Ego-MLP: one deterministic trajectory repeated K times
    auto t0 = std::chrono::steady_clock::now();
    auto out = m->mlp(status.to(dev)).to(torch::kCPU);
    r.k = req.k;
    auto one = toVector(out);
    for (int i = 0; i < req.k; ++i) r.trajectories.insert(r.trajectories.end(), one.begin(), one.end());
    r.encodeMs = msSince(t0);
    return r;
  }
  model::AttentionCapture capture;
  model::ForwardContext ctx;
  if (req.captureAttention) ctx.capture = &capture;
  // bf16: the backbone as its bf16 copy and every packed-GEMM product in bf16 (encoder and steps);
  // the adaLN schedule below stays float.
  model::ops::MatmulPrecisionScope matmuls(req.precision == "bf16" ? model::ops::MatmulPrecision::Bf16
                                                                   : model::ops::MatmulPrecision::Fp32);
  auto t0 = std::chrono::steady_clock::now();
  model::SceneBatch batch{cam.to(dev), lidar.to(dev), status.to(dev), torch::Tensor()};
  auto enc = m->net->encode(batch, &ctx);
  auto cond = enc.cond.repeat(req.k);
  if (dev.is_cuda()) torch::cuda::synchronize();
  r.encodeMs = msSince(t0);

  diffusion::SampleOptions opt;
  opt.sampler = req.sampler;
  opt.steps = req.steps > 0 ? req.steps : cfg.diffusion.sampleSteps;
  opt.eta = req.eta >= 0 ? req.eta : cfg.diffusion.eta;
  opt.k = req.k;
  opt.seed = req.seed;
  opt.perSampleNoise = req.perSampleNoise;
  opt.clipSample = req.clipSample >= 0 ? req.clipSample : cfg.diffusion.clipSample;
  opt.noiseScale = req.noiseScale > 0 ? req.noiseScale : cfg.diffusion.noiseScale;
  opt.numPoses = cfg.numPoses;
  opt.device = dev;
  if (!req.initialXt.empty()) {
    if (req.initialXt.size() != size_t(req.k) * cfg.numPoses * 3)
      throw Error("plan: initial x_t must hold K × T_f × 3 values");
    opt.initial = torch::from_blob(const_cast<float*>(req.initialXt.data()), {req.k, cfg.numPoses, 3},
                                   torch::kFloat32).clone();
    opt.startStep = req.startStep;
  }
  auto t1 = std::chrono::steady_clock::now();
  auto net = m->net;
  // Every step's adaLN modulations at once (they depend on t and the scene only).
  {
    model::ops::MatmulPrecisionScope fp32(model::ops::MatmulPrecision::Fp32);
    net->dit->prepareSchedule(cond, diffusion::samplingTimesteps(*m->sched, opt));
  }
  auto res = diffusion::sample(*m->sched, *m->norm,
                               [&](const torch::Tensor& xt, const torch::Tensor& t, int step) {
                                 capture.currentStep = step;
                                 return net->denoise(xt, t, cond, &ctx);
                               },
                               opt);
  if (dev.is_cuda()) torch::cuda::synchronize();
  r.denoiseMs = msSince(t1);
  r.k = req.k;
  r.trajectories = toVector(res.trajectories);
  r.trace = std::move(res.trace);
  r.chosen = medoidIndex(r.trajectories, r.k, r.numPoses);
  if (enc.heatmap_logits.defined()) {
    r.heatmapSize = cfg.bevSize;
    r.heatmap = toVector(torch::sigmoid(enc.heatmap_logits[0][0]));
  }
  for (auto& rec : capture.records) {
    AttentionMap a;
    a.module = rec.module;
    a.layer = rec.layer;
    a.step = rec.step;
    // Keep the first scene only (DiT maps are [K, heads, Lq, Lk]: keep sample 0, the others match in shape).
    auto w = rec.weights[0];
    a.heads = w.size(0), a.queries = w.size(1), a.keys = w.size(2);
    a.weights = toVector(w);
    r.attention.push_back(std::move(a));
  }
  return r;
}

}  // namespace td::engine::runtime
