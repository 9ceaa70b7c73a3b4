// Google Benchmark: TrajDiff encoder, one DiT step, full plans; FLOPs counted once per case with the
// LibTorch profiler (with_flops: conv2d / mm / addmm / bmm / mul / add), reported as FLOP and FLOP/s.
#include <benchmark/benchmark.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <vector>

#include "engine/core/allocator.hpp"
#include "engine/core/blas_threads.hpp"
#include "engine/diffusion/sampler.hpp"
#include "engine/model/fast_kernels.hpp"
#include "engine/model/fast_ops.hpp"
#include "engine/model/trajdiff.hpp"

using namespace td::engine;

namespace {
uint64_t countFlops(const std::function<void()>& fn) {
  // The profiler sees ATen operators on the calling thread only: count with LibTorch's own linear
  // (the model's inference linears otherwise call oneDNN's sgemm on both threads, engine/model/fast_ops.hpp).
  // Same products, same FLOPs.
  model::ops::PlainLinearScope plain;
  using namespace torch::autograd::profiler;
  using torch::profiler::impl::ProfilerConfig;
  using torch::profiler::impl::ProfilerState;
  enableProfilerLegacy(ProfilerConfig(ProfilerState::CPU, /*report_input_shapes=*/true, false, false,
                                      /*with_flops=*/true));
  fn();
  auto lists = disableProfilerLegacy();
  uint64_t f = 0;
  for (auto& l : lists)
    for (auto& e : l) f += e.flops();
  return f;
}

// The device of the model cases (BM_Encoder, BM_DitStep, BM_DenoiseLoop, BM_Plan): TD_BENCH_DEVICE
// (cpu, cuda, cuda:N; default cpu), for measuring a CUDA LibTorch build. On CUDA each timed iteration
// ends with a device synchronisation, and the bf16 cases (CPU only) are skipped.
torch::Device benchDevice() {
  static const torch::Device d(std::getenv("TD_BENCH_DEVICE") ? std::getenv("TD_BENCH_DEVICE") : "cpu");
  return d;
}
void syncDevice() {
  if (benchDevice().is_cuda()) torch::cuda::synchronize();
}

struct Bundle {
  model::ModelConfig cfg;
  model::TrajDiff net{nullptr};
  std::unique_ptr<diffusion::NoiseScheduler> sched;
  std::unique_ptr<diffusion::TrajectoryNormalizer> norm;
  model::SceneBatch in;
};

Bundle& bundle(const std::string& preset) {
  static std::map<std::string, std::unique_ptr<Bundle>> cache;
  auto& b = cache[preset];
  if (!b) {
    td::engine::configureBlasThreads();  // as the trajdiff binary does
    at::set_num_threads(2);
    torch::manual_seed(0);
    b = std::make_unique<Bundle>();
    b->cfg = model::loadModelConfig(preset);
    b->net = model::TrajDiff(b->cfg);
    b->net->eval();
    // Perturb the zero-initialised DiT output so the numbers are those of a trained-looking model.
    torch::NoGradGuard ng;
    for (auto& p : b->net->dit->parameters()) p.add_(torch::randn_like(p) * 0.02);
    b->sched = std::make_unique<diffusion::NoiseScheduler>(b->cfg.diffusion);
    b->norm = std::make_unique<diffusion::TrajectoryNormalizer>(b->cfg.norm);
    const auto& c = b->cfg;
    b->in = {torch::rand({1, 3, c.camHeight, c.camWidth}), torch::rand({1, 1, c.lidarSize, c.lidarSize}),
             torch::randn({1, 8}), torch::Tensor()};
    if (!benchDevice().is_cpu()) {
      b->net->to(benchDevice());
      b->in = {b->in.camera.to(benchDevice()), b->in.lidar.to(benchDevice()), b->in.status.to(benchDevice()), torch::Tensor()};
    }
  }
  return *b;
}

// 20 DDIM steps with K rollouts as one batch, recording the trace and preparing the schedule's adaLN
// modulations as the planner does.
torch::Tensor denoise(Bundle& b, model::DitCondition cond, int k) {
  diffusion::SampleOptions o;
  o.device = benchDevice();
  o.k = k;
  o.steps = 20;
  o.recordTrace = true;
  {
    model::ops::MatmulPrecisionScope fp32(model::ops::MatmulPrecision::Fp32);  // as the planner: float
    b.net->dit->prepareSchedule(cond, diffusion::samplingTimesteps(*b.sched, o));
  }
  return diffusion::sample(*b.sched, *b.norm,
                           [&](const torch::Tensor& xt, const torch::Tensor& t, int) {
                             return b.net->denoise(xt, t, cond);
                           },
                           o)
      .trajectories;
}

void report(benchmark::State& st, uint64_t flops) {
  st.counters["FLOP"] = benchmark::Counter(double(flops));
  st.counters["FLOPS"] = benchmark::Counter(double(flops), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Encoder(benchmark::State& st, const std::string& preset) {
  auto& b = bundle(preset);
  c10::InferenceMode im;
  auto fn = [&] {
    benchmark::DoNotOptimize(b.net->encode(b.in).cond.ego);
    syncDevice();
  };
  const uint64_t flops = countFlops(fn);
  fn();  // untimed: the first fast-path forward grows the heap to its working size (docs/results.md)
  for (auto _ : st) fn();
  report(st, flops);
}

void BM_DitStep(benchmark::State& st, const std::string& preset) {
  auto& b = bundle(preset);
  const int k = static_cast<int>(st.range(0));
  c10::InferenceMode im;
  auto cond = b.net->encode(b.in).cond.repeat(k);
  auto xt = torch::randn({k, 8, 3}).to(benchDevice());
  auto t = torch::full({k}, int64_t(500)).to(benchDevice());
  auto fn = [&] {
    benchmark::DoNotOptimize(b.net->denoise(xt, t, cond));
    syncDevice();
  };
  const uint64_t flops = countFlops(fn);
  for (auto _ : st) fn();
  report(st, flops);
}

// The bf16 cases are CPU only (the planner refuses bf16 on other devices).
bool skipOnDevice(benchmark::State& st, model::ops::MatmulPrecision precision) {
  if (precision != model::ops::MatmulPrecision::Bf16 || benchDevice().is_cpu()) return false;
  st.SkipWithError("bf16 inference is CPU only");
  return true;
}

// A full plan: the encoder once, then 20 DDIM steps with K rollouts as one batch (_bf16: as the planner
// runs `--precision bf16`, the backbone as its bf16 copy and the products in bf16).
void BM_Plan(benchmark::State& st, const std::string& preset, model::ops::MatmulPrecision precision) {
  auto& b = bundle(preset);
  const int k = static_cast<int>(st.range(0));
  c10::InferenceMode im;
  model::ops::MatmulPrecisionScope matmuls(precision);
  if (skipOnDevice(st, precision)) return;
  if (precision == model::ops::MatmulPrecision::Bf16) st.SetLabel(model::ops::bf16GemmKernel());
  auto fn = [&] {
    benchmark::DoNotOptimize(denoise(b, b.net->encode(b.in).cond.repeat(k), k));
    syncDevice();
  };
  const uint64_t flops = countFlops(fn);
  fn();  // untimed: the bf16 case makes its backbone copy on first use
  for (auto _ : st) fn();
  report(st, flops);
}

// The denoising loop alone (20 steps, no encoder): the K=10 vs K=1 cost ratio is read from this. The
// _bf16 cases run its products in bfloat16 (ops::MatmulPrecision, as `trajdiff plan --precision bf16`).
void BM_DenoiseLoop(benchmark::State& st, const std::string& preset, model::ops::MatmulPrecision precision) {
  auto& b = bundle(preset);
  const int k = static_cast<int>(st.range(0));
  c10::InferenceMode im;
  model::ops::MatmulPrecisionScope matmuls(precision);
  if (skipOnDevice(st, precision)) return;
  if (precision == model::ops::MatmulPrecision::Bf16) st.SetLabel(model::ops::bf16GemmKernel());
  auto cond = b.net->encode(b.in).cond.repeat(k);
  auto fn = [&] {
    benchmark::DoNotOptimize(denoise(b, cond, k));
    syncDevice();
  };
  const uint64_t flops = countFlops(fn);
  for (auto _ : st) fn();
  report(st, flops);
}

// The machine's matrix-multiply peak (what GFLOP/s above is compared against).
void BM_Sgemm(benchmark::State& st) {
  // OpenBLAS on both cores (LibTorch's pool idle): the machine's peak. Back to the engine's setting after.
  at::set_num_threads(2);
  td::engine::setBlasThreads(2);
  const int64_t n = st.range(0);
  auto a = torch::randn({n, n}), b = torch::randn({n, n});
  {
    c10::InferenceMode im;
    for (auto _ : st) benchmark::DoNotOptimize(torch::mm(a, b));
  }
  td::engine::configureBlasThreads();
  report(st, uint64_t(2 * n * n * n));
}

// The `paper` DiT's short attentions on one thread, as each thread runs them in a K = 10 step split
// over two: 5 samples × 8 waypoint queries × 8 heads of 32, onto the 64 Q_BEV keys shared by the
// samples (range 64) or onto each sample's own 8 tokens (range 8).
void BM_Attention(benchmark::State& st) {
  const int64_t B = 5, L = 8, H = 8, d = 32, keys = st.range(0);
  const bool shared = keys == 64;
  torch::manual_seed(3);
  auto q = torch::randn({B, L, H, d});
  auto k = torch::randn({shared ? 1 : B, H, keys, d}), v = torch::randn({shared ? 1 : B, H, keys, d});
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  {
    c10::InferenceMode im;
    for (auto _ : st) benchmark::DoNotOptimize(model::ops::smallAttention(q, k, v, 1.0 / std::sqrt(double(d))));
  }
  at::set_num_threads(threads);
  report(st, uint64_t(2 * 2 * B * L * H * keys * d));  // q·kᵀ and p·v
}

// The packed GEMM's kernels on one thread, on the `paper` DiT step's products as one thread runs them in
// a K = 10 step (40 rows: 5 samples x 8 waypoints) over one block's six weights (QKV, out, cross Q,
// cross out, MLP up, MLP down), all 24 of the step in turn: range(0) = 2 the AVX-512 float kernel, 1 the
// AVX2 one; 13, 12, 11 the bf16 kernels (VDPBF16PS, emulated on AVX-512, emulated on AVX2), inputs
// converted to bf16 inside the timing as linear() does. Kernels the CPU lacks are skipped.
void BM_PackedGemm(benchmark::State& st) {
  namespace d = model::ops::detail;
  const int kernel = static_cast<int>(st.range(0));
  const bool bf16 = kernel > 10;
  const int isa = bf16 ? kernel - 10 : kernel;
  if (isa > (bf16 ? d::bf16IsaValue() : d::gemmIsaValue())) {
    st.SkipWithError("kernel not available on this CPU");
    return;
  }
  const int64_t m = 40;
  const std::vector<std::pair<int64_t, int64_t>> shapes{{768, 256}, {256, 256}, {256, 256},
                                                        {256, 256}, {1024, 256}, {256, 1024}};
  torch::manual_seed(5);
  std::vector<std::vector<float>> wf;
  std::vector<std::vector<uint16_t>> wb;
  uint64_t flops = 0;
  for (int blk = 0; blk < 4; ++blk)
    for (auto [n, k] : shapes) {
      auto w = torch::randn({n, k});
      if (bf16) {
        wb.emplace_back(d::packedPanels(n) * d::bf16Pairs(k) * 64);
        d::packWeightBf16(w.data_ptr<float>(), k, n, k, wb.back().data());
      } else {
        wf.emplace_back(d::packedPanels(n) * k * d::kPanel);
        d::packWeight(w.data_ptr<float>(), k, n, k, wf.back().data());
      }
      flops += 2 * m * n * k;
    }
  auto x = torch::randn({m, 1024}) * 0.1;
  std::vector<float> c(m * 1024);
  std::vector<uint16_t> xb(m * 1024);
  for (auto _ : st) {
    size_t j = 0;
    for (int blk = 0; blk < 4; ++blk)
      for (auto [n, k] : shapes) {
        const int64_t panels = d::packedPanels(n);
        if (bf16) {
          d::toBf16Rows(x.data_ptr<float>(), m, 1024, k, xb.data(), k);
          d::packedGemmBf16(xb.data(), m, k, wb[j].data(), d::bf16Pairs(k), n, 0, panels, c.data(), n, isa);
        } else {
          d::packedGemm(x.data_ptr<float>(), m, 1024, wf[j].data(), k, n, 0, panels, c.data(), n, isa);
        }
        ++j;
      }
    benchmark::DoNotOptimize(c.data());
  }
  st.SetLabel(bf16 ? (isa == 3 ? "bf16 avx512_bf16" : isa == 2 ? "bf16 avx512-emulated" : "bf16 avx2-emulated")
                   : (isa == 2 ? "fp32 avx512" : "fp32 avx2"));
  report(st, flops);
}

// The cores' arithmetic peak: independent FMA chains in registers on every thread, no memory traffic.
// Every GFLOP/s above is bounded by it (the OpenBLAS sgemm above is held to AVX2 by this workplace's
// OPENBLAS_CORETYPE, so it is not the ceiling on an AVX-512 CPU). AVX-512 where the CPU has it, else AVX2.
typedef float v8f __attribute__((vector_size(32)));
typedef float v16f __attribute__((vector_size(64)));
template <typename V, int N>
inline __attribute__((always_inline)) float fmaChains(int64_t iters) {
  V acc[N];
  const V x = V{} + 0.9999999f, y = V{} + 1e-7f;
  for (int i = 0; i < N; ++i) acc[i] = V{} + float(i);
  for (int64_t it = 0; it < iters; ++it) {
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) acc[i] = acc[i] * x + y;  // contracted to one FMA per vector
  }
  float sum = 0.f;
  for (int i = 0; i < N; ++i) sum += acc[i][0];
  return sum;
}
__attribute__((target("arch=x86-64-v4"), noinline)) float fmaPeakAvx512(int64_t iters) {
  return fmaChains<v16f, 24>(iters);
}
__attribute__((target("arch=x86-64-v3"), noinline)) float fmaPeakAvx2(int64_t iters) {
  return fmaChains<v8f, 12>(iters);
}

void BM_FmaPeak(benchmark::State& st) {
  __builtin_cpu_init();
  const bool avx512 = __builtin_cpu_supports("avx512f");
  if (!avx512 && !(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))) {
    st.SkipWithError("no AVX2 + FMA");
    return;
  }
  at::set_num_threads(2);  // as the model benchmarks run
  const int threads = at::get_num_threads();
  const int64_t iters = 2000000;
  for (auto _ : st)
    at::parallel_for(0, threads, 1, [&](int64_t t0, int64_t t1) {
      for (int64_t t = t0; t < t1; ++t) benchmark::DoNotOptimize(avx512 ? fmaPeakAvx512(iters) : fmaPeakAvx2(iters));
    });
  const int64_t perIter = avx512 ? 24 * 16 : 12 * 8;  // lanes per chain step
  st.SetLabel(avx512 ? "avx512" : "avx2");
  report(st, uint64_t(threads) * iters * perIter * 2);
}
}  // namespace

constexpr auto kFp32 = model::ops::MatmulPrecision::Fp32, kBf16 = model::ops::MatmulPrecision::Bf16;
BENCHMARK(BM_FmaPeak)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Attention)->Arg(64)->Arg(8)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PackedGemm)->Arg(2)->Arg(1)->Arg(13)->Arg(12)->Arg(11)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sgemm)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Encoder, small, std::string("small"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DitStep, small, std::string("small"))->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DenoiseLoop, small, std::string("small"), kFp32)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Plan, small, std::string("small"), kFp32)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Encoder, paper, std::string("paper"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DitStep, paper, std::string("paper"))->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DenoiseLoop, paper, std::string("paper"), kFp32)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Plan, paper, std::string("paper"), kFp32)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DenoiseLoop, paper_bf16, std::string("paper"), kBf16)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Plan, paper_bf16, std::string("paper"), kBf16)->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);
int main(int argc, char** argv) {
  td::engine::tuneAllocator();         // first thing, as the trajdiff binary does
  td::engine::configureBlasThreads();  // before any matrix product, as the trajdiff binary does
  benchmark::AddCustomContext("blas", td::engine::blasDescription());
  benchmark::AddCustomContext("allocator", td::engine::allocatorDescription());
  try {
    const torch::Device d = benchDevice();
    if (d.is_cuda() && !torch::cuda::is_available()) {
      std::fprintf(stderr, "bench_model: TD_BENCH_DEVICE=%s, but this LibTorch has no CUDA device\n", d.str().c_str());
      return 2;
    }
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "bench_model: TD_BENCH_DEVICE: %s\n", e.what_without_backtrace());
    return 2;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
