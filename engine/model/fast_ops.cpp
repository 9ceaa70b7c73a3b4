// Inference linear layers through oneDNN's sgemm or a column split over OpenBLAS; GELU(tanh) through
// sigmoid. See fast_ops.hpp for why.
#include "engine/model/fast_ops.hpp"

#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>
#include <c10/core/InferenceMode.h>
#include <dlfcn.h>
#include <torch/nn/functional/linear.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace td::engine::model::ops {

namespace {
// oneDNN's row-major sgemm (dnnl.h): C = alpha·op(A)·op(B) + beta·C; 0 is dnnl_success.
using DnnlSgemm = int (*)(char, char, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*,
                          int64_t, float, float*, int64_t);

// Thresholds measured on the 2-core dev machine (results.md, "Planner benchmarks"; [m, k] x [k, n]):
// - OpenBLAS split: pays once the weight matrix is about half a megabyte or the product a few million
//   multiply-adds; below that the fork/join costs more than it saves.
// - oneDNN: its sgemm costs a few microseconds more per call than OpenBLAS's, so the smallest products
//   (the `small` preset's 64-wide layers) stay on LibTorch's path; from 32 k weights or a million
//   multiply-adds on it is faster (2-3x at the `paper` DiT's sizes), and the split pays from two
//   million multiply-adds.
constexpr int64_t kMinWeightElems = 128 * 1024;
constexpr int64_t kMinMacs = 2 * 1024 * 1024;
constexpr int64_t kDnnlMinWeightElems = 32 * 1024;
constexpr int64_t kDnnlMinMacs = 1024 * 1024;
constexpr int64_t kDnnlSplitMacs = 2 * 1024 * 1024;
constexpr int64_t kMinColumnsPerThread = 64;
constexpr int64_t kColumnAlign = 16;  // 64 bytes: no two threads write the same cache line of a row

LinearBackend chooseBackend() {
  const char* e = std::getenv("TD_LINEAR");
  const bool haveDnnl = dnnlSgemmAvailable();
  if (e && std::strcmp(e, "plain") == 0) return LinearBackend::Plain;
  if (e && std::strcmp(e, "split") == 0) return LinearBackend::Split;
  return haveDnnl ? LinearBackend::Dnnl : LinearBackend::Split;
}

DnnlSgemm dnnlSgemm() {
  // Debian's LibTorch links the system oneDNN (libdnnl.so.2), whose C API is visible; an official
  // LibTorch build hides its static copy, and then this is null.
  static const DnnlSgemm fn = reinterpret_cast<DnnlSgemm>(dlsym(RTLD_DEFAULT, "dnnl_sgemm"));
  return fn;
}

// [c0, c1) of n columns for thread t of `threads`, on 16-column boundaries.
std::pair<int64_t, int64_t> columns(int64_t n, int64_t t, int64_t threads) {
  const int64_t c0 = (n * t / threads) / kColumnAlign * kColumnAlign;
  const int64_t c1 = t + 1 == threads ? n : (n * (t + 1) / threads) / kColumnAlign * kColumnAlign;
  return {c0, c1};
}

thread_local bool forcePlain = false;

bool canSplit() { return at::get_num_threads() > 1 && !at::in_parallel_region(); }
}  // namespace

bool dnnlSgemmAvailable() { return dnnlSgemm() != nullptr; }

PlainLinearScope::PlainLinearScope() : previous_(forcePlain) { forcePlain = true; }
PlainLinearScope::~PlainLinearScope() { forcePlain = previous_; }

LinearBackend linearBackend() {
  static const LinearBackend b = chooseBackend();
  return b;
}

bool splitsLinear(int64_t m, int64_t n, int64_t k) {
  if (!canSplit()) return false;
  const int64_t threads = at::get_num_threads();
  switch (linearBackend()) {
    case LinearBackend::Plain: return false;
    case LinearBackend::Dnnl: return n >= threads * kMinColumnsPerThread && m * n * k >= kDnnlSplitMacs;
    case LinearBackend::Split:
      return n >= threads * kMinColumnsPerThread && (n * k >= kMinWeightElems || m * n * k >= kMinMacs);
  }
  return false;
}

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  const bool fastOk = !c10::GradMode::is_enabled() && x.device().is_cpu() && w.device().is_cpu() &&
                      x.scalar_type() == torch::kFloat && w.scalar_type() == torch::kFloat && x.dim() >= 1 &&
                      w.dim() == 2 && w.size(1) == x.size(-1) &&
                      (!b.defined() || (b.scalar_type() == torch::kFloat && b.dim() == 1 && b.size(0) == w.size(0)));
  const auto backend = linearBackend();
  if (!fastOk || forcePlain || backend == LinearBackend::Plain) return torch::nn::functional::linear(x, w, b);
  const int64_t k = x.size(-1), n = w.size(0);
  const int64_t m = k > 0 ? x.numel() / k : 0;
  if (m == 0 || n == 0 || k == 0) return torch::nn::functional::linear(x, w, b);
  const bool split = splitsLinear(m, n, k);
  if (backend == LinearBackend::Split && !split) return torch::nn::functional::linear(x, w, b);
  if (backend == LinearBackend::Dnnl && n * k < kDnnlMinWeightElems && m * n * k < kDnnlMinMacs)
    return torch::nn::functional::linear(x, w, b);

  // sgemm wants unit column strides and row strides of at least k (an expanded input has row stride 0).
  auto x2 = x.reshape({m, k});
  if (x2.stride(1) != 1 || (m > 1 && x2.stride(0) < k)) x2 = x2.contiguous();
  auto w2 = w.stride(1) == 1 && (n == 1 || w.stride(0) >= k) ? w : w.contiguous();
  // The output starts as the bias (or zero) and both paths accumulate into it (beta = 1).
  auto out = b.defined() ? b.expand({m, n}).clone(at::MemoryFormat::Contiguous) : torch::zeros({m, n}, x.options());
  const int64_t threads = split ? at::get_num_threads() : 1;
  if (backend == LinearBackend::Dnnl) {
    // Each thread multiplies into its own columns with a single-threaded oneDNN sgemm (oneDNN runs
    // on one thread inside an OpenMP region); raw pointers, so no ATen state is needed in the workers.
    const float* xp = x2.data_ptr<float>();
    const float* wp = w2.data_ptr<float>();
    float* op = out.data_ptr<float>();
    const int64_t lda = std::max(k, x2.stride(0)), ldb = std::max(k, w2.stride(0));
    auto run = [&](int64_t t) {
      const auto [c0, c1] = columns(n, t, threads);
      if (c1 <= c0) return 0;
      return dnnlSgemm()('N', 'T', m, c1 - c0, k, 1.f, xp, lda, wp + c0 * ldb, ldb, 1.f, op + c0, n);
    };
    std::atomic<int> status{0};
    if (threads == 1) {
      status = run(0);
    } else {
      at::parallel_for(0, threads, 1, [&](int64_t t0, int64_t t1) {
        for (int64_t t = t0; t < t1; ++t)
          if (int s = run(t)) status = s;
      });
    }
    TORCH_CHECK(status.load() == 0, "oneDNN sgemm failed with status ", status.load(), " on [", m, ", ", k,
                "] x [", k, ", ", n, "]");
  } else {
    // OpenBLAS is single-threaded next to LibTorch's pool: each thread runs it into out[:, c0:c1], a
    // strided view that sgemm writes in place (leading dimension n).
    auto wt = w2.t();
    const bool inference = c10::InferenceMode::is_enabled();
    at::parallel_for(0, threads, 1, [&](int64_t t0, int64_t t1) {
      c10::InferenceMode im(inference);  // thread-local: the worker must match the caller
      c10::AutoGradMode ng(false);
      for (int64_t t = t0; t < t1; ++t) {
        const auto [c0, c1] = columns(n, t, threads);
        if (c1 <= c0) continue;
        auto o = out.narrow(1, c0, c1 - c0);
        at::addmm_out(o, o, x2, wt.narrow(1, c0, c1 - c0));
      }
    });
  }
  auto sizes = x.sizes().vec();
  sizes.back() = n;
  return out.view(sizes);
}

bool smallAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (c10::GradMode::is_enabled() || forcePlain || linearBackend() == LinearBackend::Plain) return false;
  if (q.dim() != 4 || k.dim() != 4 || v.dim() != 4) return false;
  for (const auto* t : {&q, &k, &v})
    if (!t->device().is_cpu() || t->scalar_type() != torch::kFloat || t->stride(3) != 1) return false;
  const int64_t B = q.size(0), H = q.size(2), d = q.size(3), Lk = k.size(2);
  return (k.size(0) == B || k.size(0) == 1) && k.sizes() == v.sizes() && k.size(1) == H && k.size(3) == d &&
         Lk * d <= 4096 && Lk > 0;
}

namespace {
// e^x for the softmax, in float: 2^(x·log2 e) split into 2^n · 2^f with |f| ≤ 1/2 and a degree-6
// polynomial for 2^f (relative error ≈ 2e-7). Written so the compiler vectorises the loops calling it.
inline float expApprox(float x) {
  x = std::min(std::max(x, -87.f), 88.f);
  const float t = x * 1.44269504088896341f;
  const float n = (t + 12582912.f) - 12582912.f;  // round to nearest (1.5·2^23 trick)
  const float f = (t - n) * 0.693147180559945309f;  // ln 2 · fraction: e^f = 2^(t - n)
  const float p =
      1.f + f * (1.f + f * (0.5f + f * (1.f / 6 + f * (1.f / 24 + f * (1.f / 120 + f * (1.f / 720))))));
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  float scaleBits;
  std::memcpy(&scaleBits, &bits, sizeof scaleBits);
  return p * scaleBits;
}

// One (batch, head): rows q_i (stride qs1) onto keys/values (row stride ks2/vs2). kT is scratch of
// d·Lk floats, s of Lk. Vectorised over the keys for the scores and over d for the output (the omp simd
// pragmas: -O2's cost model would not vectorise loops of unknown length).
__attribute__((target_clones("avx2", "default"))) void attendPair(
    const float* q, int64_t qs1, const float* k, int64_t ks2, const float* v, int64_t vs2, int64_t Lq,
    int64_t Lk, int64_t d, float scale, float* out, int64_t os1, float* probs, float* kT, float* s) {
  for (int64_t j = 0; j < Lk; ++j)
    for (int64_t e = 0; e < d; ++e) kT[e * Lk + j] = k[j * ks2 + e] * scale;
  for (int64_t i = 0; i < Lq; ++i) {
    const float* qi = q + i * qs1;
    for (int64_t j = 0; j < Lk; ++j) s[j] = 0.f;
    for (int64_t e = 0; e < d; ++e) {
      const float qe = qi[e];
      const float* row = kT + e * Lk;
#pragma omp simd
      for (int64_t j = 0; j < Lk; ++j) s[j] += qe * row[j];
    }
    float mx = s[0];
#pragma omp simd reduction(max : mx)
    for (int64_t j = 1; j < Lk; ++j) mx = std::max(mx, s[j]);
    float sum = 0.f;
#pragma omp simd reduction(+ : sum)
    for (int64_t j = 0; j < Lk; ++j) {
      s[j] = expApprox(s[j] - mx);
      sum += s[j];
    }
    const float inv = 1.f / sum;
    float* oi = out + i * os1;
    for (int64_t e = 0; e < d; ++e) oi[e] = 0.f;
    for (int64_t j = 0; j < Lk; ++j) {
      const float w = s[j] * inv;
      if (probs) probs[i * Lk + j] = w;
      const float* vj = v + j * vs2;
#pragma omp simd
      for (int64_t e = 0; e < d; ++e) oi[e] += w * vj[e];
    }
  }
}
}  // namespace

torch::Tensor smallAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                             double scale, torch::Tensor* probs) {
  TORCH_CHECK(smallAttentionApplies(q, k, v), "smallAttention: unsupported inputs q ", q.sizes(), " k ",
              k.sizes(), " v ", v.sizes());
  const int64_t B = q.size(0), Lq = q.size(1), H = q.size(2), d = q.size(3), Lk = k.size(2);
  const bool sharedKeys = k.size(0) == 1 && B > 1;
  auto out = torch::empty({B, Lq, H * d}, q.options());
  float* pp = nullptr;
  if (probs) {
    *probs = torch::empty({B, H, Lq, Lk}, q.options());
    pp = probs->data_ptr<float>();
  }
  const float* qp = q.data_ptr<float>();
  const float* kp = k.data_ptr<float>();
  const float* vp = v.data_ptr<float>();
  float* op = out.data_ptr<float>();
  const int64_t qs0 = q.stride(0), qs1 = q.stride(1), qs2 = q.stride(2);
  const int64_t ks0 = sharedKeys ? 0 : k.stride(0), ks1 = k.stride(1), ks2 = k.stride(2);
  const int64_t vs0 = sharedKeys ? 0 : v.stride(0), vs1 = v.stride(1), vs2 = v.stride(2);
  const float sc = static_cast<float>(scale);
  // One (batch, head) pair per task; small problems run on the calling thread.
  const int64_t pairs = B * H, work = Lq * Lk * d;
  const int64_t grain = std::max<int64_t>(1, 32768 / std::max<int64_t>(1, work));
  at::parallel_for(0, pairs, grain, [&](int64_t p0, int64_t p1) {
    std::vector<float> kT(static_cast<size_t>(d * Lk)), s(static_cast<size_t>(Lk));
    for (int64_t p = p0; p < p1; ++p) {
      const int64_t b = p / H, h = p % H;
      attendPair(qp + b * qs0 + h * qs2, qs1, kp + b * ks0 + h * ks1, ks2, vp + b * vs0 + h * vs1, vs2, Lq, Lk,
                 d, sc, op + b * Lq * H * d + h * d, H * d, pp ? pp + (b * H + h) * Lq * Lk : nullptr, kT.data(),
                 s.data());
    }
  });
  return out;
}

torch::Tensor geluTanh(const torch::Tensor& x) {
  if (c10::GradMode::is_enabled() || !x.device().is_cpu()) return at::gelu(x, "tanh");
  // 0.5·x·(1 + tanh(√(2/π)(x + 0.044715 x³))) = x·sigmoid(x·(2√(2/π) + 2√(2/π)·0.044715·x²))
  constexpr double a = 1.5957691216057308, c = 0.0713548162726009;
  auto s = x * x;
  s.mul_(c).add_(a).mul_(x).sigmoid_();
  return s.mul_(x);
}

}  // namespace td::engine::model::ops
