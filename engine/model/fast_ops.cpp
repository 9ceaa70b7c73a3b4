// Inference linear layers through oneDNN's sgemm or a column split over OpenBLAS; GELU(tanh) through
// sigmoid. See fast_ops.hpp for why.
#include "engine/model/fast_ops.hpp"

#include "engine/model/fast_kernels.hpp"

#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>
#include <c10/core/InferenceMode.h>
#include <dlfcn.h>
#include <torch/nn/functional/linear.h>

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <unordered_map>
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
// The packed GEMM's split over threads pays from two million multiply-adds, or from 128 k weights
// (half a megabyte: a few-row product streaming them is bound by memory, which two cores share out);
// measured on the `small` DiT at K = 10 (1 M multiply-adds over 12 k weights: the split lost 20 %)
// and the `paper` DiT at K = 1 (1.5 M over 196 k weights: the split won 5 %).
constexpr int64_t kPackedSplitMacs = 2048 * 1024;
constexpr int64_t kPackedSplitWeights = 128 * 1024;
constexpr int64_t kMinColumnsPerThread = 64;
constexpr int64_t kColumnAlign = 16;  // 64 bytes: no two threads write the same cache line of a row

LinearBackend chooseBackend() {
  const char* e = std::getenv("TD_LINEAR");
  const bool haveDnnl = dnnlSgemmAvailable();
  if (e && std::strcmp(e, "plain") == 0) return LinearBackend::Plain;
  if (e && std::strcmp(e, "split") == 0) return LinearBackend::Split;
  if (e && std::strcmp(e, "dnnl") == 0 && haveDnnl) return LinearBackend::Dnnl;
  if (detail::packedGemmAvailable() && !(e && std::strcmp(e, "dnnl") == 0)) return LinearBackend::Packed;
  return haveDnnl ? LinearBackend::Dnnl : LinearBackend::Split;
}

// The backend for products too large for the packed GEMM.
LinearBackend largeBackend() { return dnnlSgemmAvailable() ? LinearBackend::Dnnl : LinearBackend::Split; }

// ---- Packed weights ----------------------------------------------------------------------------------
// Keyed by (storage, offset, shape, row stride), so the views a module hands out each call (the chunks
// of in_proj_weight) find the same entry. An entry holds its storage weakly: while the storage lives,
// its address cannot be reused, and once it is freed the entry is dropped. The storage's version counter
// (bumped by every in-place write: optimiser steps, checkpoint loads) tells a stale packing.
struct PackedKey {
  const void* storage;
  int64_t offset, n, k, ldw;
  bool bf16;  // the bfloat16 packing (packWeightBf16) or the float one
  bool operator==(const PackedKey& o) const {
    return storage == o.storage && offset == o.offset && n == o.n && k == o.k && ldw == o.ldw && bf16 == o.bf16;
  }
};
struct PackedKeyHash {
  size_t operator()(const PackedKey& key) const {
    size_t h = std::hash<const void*>()(key.storage);
    for (int64_t v : {key.offset, key.n, key.k, key.ldw, int64_t(key.bf16)}) h = h * 1000003u ^ std::hash<int64_t>()(v);
    return h;
  }
};
struct PackedWeight {
  explicit PackedWeight(const c10::Storage& s) : storage(s.getWeakStorageImpl()) {}
  c10::weak_intrusive_ptr<c10::StorageImpl> storage;
  uint32_t version = 0;
  torch::Tensor packed;  // float [panels · k · 32], or bf16 bits as int16 [panels · ceil(k / 2) · 64]
};

std::mutex packedMutex;
std::unordered_map<PackedKey, std::shared_ptr<const PackedWeight>, PackedKeyHash> packedCache;

// The packed form of w [n, k] (float, or bf16 when bf16), or null when w cannot be cached (an inference
// tensor has no version counter, so a write to it could not be told).
std::shared_ptr<const PackedWeight> packedWeight(const torch::Tensor& w, bool bf16) {
  if (w.is_inference() || !w.has_storage()) return nullptr;
  const int64_t n = w.size(0), k = w.size(1), ldw = n > 1 ? w.stride(0) : k;
  const PackedKey key{w.storage().unsafeGetStorageImpl(), w.storage_offset(), n, k, ldw, bf16};
  const uint32_t version = w._version();
  std::lock_guard<std::mutex> lock(packedMutex);
  auto it = packedCache.find(key);
  if (it != packedCache.end() && !it->second->storage.expired() && it->second->version == version) return it->second;
  if (packedCache.size() >= 256)  // drop the entries of freed weights now and then
    for (auto e = packedCache.begin(); e != packedCache.end();)
      e = e->second->storage.expired() ? packedCache.erase(e) : std::next(e);
  auto entry = std::make_shared<PackedWeight>(w.storage());
  entry->version = version;
  const int64_t panels = detail::packedPanels(n);
  if (bf16) {
    entry->packed = torch::empty({panels * detail::bf16Pairs(k) * 2 * detail::kPanel},
                                 torch::TensorOptions().dtype(torch::kInt16));
    auto* out = reinterpret_cast<uint16_t*>(entry->packed.data_ptr<int16_t>());
    detail::packWeightBf16(w.data_ptr<float>(), ldw, n, k, out);
  } else {
    entry->packed = torch::empty({panels * k * detail::kPanel}, torch::TensorOptions().dtype(torch::kFloat));
    detail::packWeight(w.data_ptr<float>(), ldw, n, k, entry->packed.data_ptr<float>());
  }
  packedCache[key] = entry;
  return entry;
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
thread_local MatmulPrecision precision = MatmulPrecision::Fp32;

bool canSplit() { return at::get_num_threads() > 1 && !at::in_parallel_region(); }
}  // namespace

bool dnnlSgemmAvailable() { return dnnlSgemm() != nullptr; }

PlainLinearScope::PlainLinearScope() : previous_(forcePlain) { forcePlain = true; }
PlainLinearScope::~PlainLinearScope() { forcePlain = previous_; }

MatmulPrecisionScope::MatmulPrecisionScope(MatmulPrecision p) : previous_(precision) { precision = p; }
MatmulPrecisionScope::~MatmulPrecisionScope() { precision = previous_; }
MatmulPrecision matmulPrecision() { return precision; }

LinearBackend linearBackend() {
  static const LinearBackend b = chooseBackend();
  return b;
}

PackedCacheStats packedCacheStats() {
  std::lock_guard<std::mutex> lock(packedMutex);
  PackedCacheStats st;
  for (const auto& e : packedCache)
    if (!e.second->storage.expired()) {
      ++st.entries;
      (e.first.bf16 ? st.bf16Values : st.floats) += e.second->packed.numel();
    }
  return st;
}

namespace {
bool splitsFor(LinearBackend backend, int64_t m, int64_t n, int64_t k) {
  if (!canSplit()) return false;
  const int64_t threads = at::get_num_threads();
  switch (backend) {
    case LinearBackend::Plain: return false;
    case LinearBackend::Packed:
      return n >= threads * detail::kPanel && (m * n * k >= kPackedSplitMacs || n * k >= kPackedSplitWeights);
    case LinearBackend::Dnnl: return n >= threads * kMinColumnsPerThread && m * n * k >= kDnnlSplitMacs;
    case LinearBackend::Split:
      return n >= threads * kMinColumnsPerThread && (n * k >= kMinWeightElems || m * n * k >= kMinMacs);
  }
  return false;
}
}  // namespace

bool splitsLinear(int64_t m, int64_t n, int64_t k) {
  auto backend = linearBackend();
  if (backend == LinearBackend::Packed && m > kPackedMaxRows) backend = largeBackend();
  return splitsFor(backend, m, n, k);
}

namespace {
// What linearImpl applies to each thread's columns right after its product, while they are in cache.
struct Epilogue {
  enum Kind { None, Gelu, GatedAdd } kind = None;
  // GatedAdd: y = z + gate[row / L] · y, z [m, n] contiguous, gate rows of stride gs0 (0: one row).
  const float* z = nullptr;
  const float* gate = nullptr;
  int64_t gs0 = 0, L = 1;
  void apply(float* y, int64_t m, int64_t n, int64_t c0, int64_t c1) const {
    if (kind == Gelu) detail::geluColumns(y, n, m, c0, c1);
    if (kind == GatedAdd) detail::gatedAddColumns(y, y, z, n, gate, gs0, L, 0, m, c0, c1);
  }
};

bool fastLinearInputs(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return fastPathsEnabled() && x.device().is_cpu() && w.device().is_cpu() && x.scalar_type() == torch::kFloat &&
         w.scalar_type() == torch::kFloat && x.dim() >= 1 && w.dim() == 2 && w.size(1) == x.size(-1) &&
         (!b.defined() || (b.scalar_type() == torch::kFloat && b.dim() == 1 && b.size(0) == w.size(0)));
}

// out[:, c0:c1] = bias[c0:c1] (zero without a bias) on every row of out [m, n].
void initColumns(float* out, int64_t m, int64_t n, const float* bias, int64_t c0, int64_t c1) {
  for (int64_t r = 0; r < m; ++r) {
    float* o = out + r * n + c0;
    if (bias)
      std::memcpy(o, bias + c0, sizeof(float) * (c1 - c0));
    else
      std::memset(o, 0, sizeof(float) * (c1 - c0));
  }
}

// LibTorch's linear, then the epilogue on its (contiguous) output in one pass.
torch::Tensor plainLinear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                          const Epilogue& ep) {
  auto y = torch::nn::functional::linear(x, w, b);
  if (ep.kind == Epilogue::None) return y;
  y = y.contiguous();
  const int64_t n = w.size(0), m = y.numel() / std::max<int64_t>(1, n);
  ep.apply(y.data_ptr<float>(), m, n, 0, n);
  return y;
}

// The fast linear (see fast_ops.hpp) for inputs fastLinearInputs() accepts, with an epilogue.
torch::Tensor linearImpl(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                         const Epilogue& ep) {
  auto backend = linearBackend();
  if (backend == LinearBackend::Plain) return plainLinear(x, w, b, ep);
  const int64_t k = x.size(-1), n = w.size(0);
  const int64_t m = k > 0 ? x.numel() / k : 0;
  if (m == 0 || n == 0 || k == 0) return plainLinear(x, w, b, ep);
  std::shared_ptr<const PackedWeight> packed;
  // bf16 products (MatmulPrecisionScope) where the packed GEMM serves this one; others stay float.
  const bool bf16 = backend == LinearBackend::Packed && precision == MatmulPrecision::Bf16;
  if (backend == LinearBackend::Packed) {
    if (m <= kPackedMaxRows && w.stride(1) == 1) packed = packedWeight(w, bf16);
    if (!packed) backend = largeBackend();
  }
  const bool split = splitsFor(backend, m, n, k);
  if (backend == LinearBackend::Split && !split) return plainLinear(x, w, b, ep);
  if (backend == LinearBackend::Dnnl && n * k < kDnnlMinWeightElems && m * n * k < kDnnlMinMacs)
    return plainLinear(x, w, b, ep);

  // sgemm wants unit column strides and row strides of at least k (an expanded input has row stride 0).
  auto x2 = x.reshape({m, k});
  if (x2.stride(1) != 1 || (m > 1 && x2.stride(0) < k)) x2 = x2.contiguous();
  auto w2 = w.stride(1) == 1 && (n == 1 || w.stride(0) >= k) ? w : w.contiguous();
  // The output starts as the bias (or zero) and every path accumulates into it (beta = 1); each thread
  // sets its own columns right before multiplying into them (initColumns).
  auto out = torch::empty({m, n}, x.options());
  float* op = out.data_ptr<float>();
  torch::Tensor bc = b.defined() ? b.contiguous() : b;
  const float* bias = bc.defined() ? bc.data_ptr<float>() : nullptr;
  const int64_t threads = split ? at::get_num_threads() : 1;
  if (packed) {
    // Whole 32-column panels per thread; each applies the epilogue to its columns.
    const float* xp = x2.data_ptr<float>();
    const int64_t lda = m > 1 ? x2.stride(0) : k, panels = detail::packedPanels(n);
    // bf16: the rows converted once, before the split (the weights were converted when packed).
    torch::Tensor xb;
    uint16_t* xbp = nullptr;
    const int64_t kp = detail::bf16Pairs(k);
    if (bf16) {
      xb = torch::empty({m, 2 * kp}, torch::TensorOptions().dtype(torch::kInt16));
      xbp = reinterpret_cast<uint16_t*>(xb.data_ptr<int16_t>());
      detail::toBf16Rows(xp, m, lda, k, xbp, 2 * kp);
    }
    auto run = [&](int64_t t) {
      const int64_t p0 = panels * t / threads, p1 = panels * (t + 1) / threads;
      if (p1 <= p0) return;
      initColumns(op, m, n, bias, p0 * detail::kPanel, std::min(n, p1 * detail::kPanel));
      if (bf16)
        detail::packedGemmBf16(xbp, m, 2 * kp, reinterpret_cast<const uint16_t*>(packed->packed.data_ptr<int16_t>()),
                               kp, n, p0, p1, op, n);
      else
        detail::packedGemm(xp, m, lda, packed->packed.data_ptr<float>(), k, n, p0, p1, op, n);
      ep.apply(op, m, n, p0 * detail::kPanel, std::min(n, p1 * detail::kPanel));
    };
    if (threads == 1) {
      run(0);
    } else {
      at::parallel_for(0, threads, 1, [&](int64_t t0, int64_t t1) {
        for (int64_t t = t0; t < t1; ++t) run(t);
      });
    }
  } else if (backend == LinearBackend::Dnnl) {
    // Each thread multiplies into its own columns with a single-threaded oneDNN sgemm (oneDNN runs
    // on one thread inside an OpenMP region); raw pointers, so no ATen state is needed in the workers.
    const float* xp = x2.data_ptr<float>();
    const float* wp = w2.data_ptr<float>();
    const int64_t lda = std::max(k, x2.stride(0)), ldb = std::max(k, w2.stride(0));
    auto run = [&](int64_t t) {
      const auto [c0, c1] = columns(n, t, threads);
      if (c1 <= c0) return 0;
      initColumns(op, m, n, bias, c0, c1);
      const int s = dnnlSgemm()('N', 'T', m, c1 - c0, k, 1.f, xp, lda, wp + c0 * ldb, ldb, 1.f, op + c0, n);
      if (s == 0) ep.apply(op, m, n, c0, c1);
      return s;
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
        initColumns(op, m, n, bias, c0, c1);
        auto o = out.narrow(1, c0, c1 - c0);
        at::addmm_out(o, o, x2, wt.narrow(1, c0, c1 - c0));
        ep.apply(op, m, n, c0, c1);
      }
    });
  }
  auto sizes = x.sizes().vec();
  sizes.back() = n;
  return out.view(sizes);
}
}  // namespace

bool fastPathsEnabled() {
  return !c10::GradMode::is_enabled() && !forcePlain && linearBackend() != LinearBackend::Plain;
}

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (!fastLinearInputs(x, w, b)) return torch::nn::functional::linear(x, w, b);
  return linearImpl(x, w, b, {});
}

torch::Tensor linearGelu(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (!fastLinearInputs(x, w, b)) return geluTanh(torch::nn::functional::linear(x, w, b));
  Epilogue ep;
  ep.kind = Epilogue::Gelu;
  return linearImpl(x, w, b, ep);
}

torch::Tensor linearGatedAdd(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                             const torch::Tensor& z, const torch::Tensor& gate) {
  const int64_t n = w.size(0);
  const bool fast = fastLinearInputs(x, w, b) && x.dim() == 3 && z.dim() == 3 && z.size(0) == x.size(0) &&
                    z.size(1) == x.size(1) && z.size(2) == n && z.is_contiguous() && z.scalar_type() == torch::kFloat &&
                    gate.dim() == 2 && gate.size(1) == n && (gate.size(0) == 1 || gate.size(0) == x.size(0)) &&
                    gate.stride(1) == 1 && gate.scalar_type() == torch::kFloat;
  if (!fast) return z + gate.unsqueeze(1) * torch::nn::functional::linear(x, w, b);
  Epilogue ep;
  ep.kind = Epilogue::GatedAdd;
  ep.z = z.data_ptr<float>();
  ep.gate = gate.data_ptr<float>();
  ep.gs0 = gate.size(0) == 1 ? 0 : gate.stride(0);
  ep.L = x.size(1);
  return linearImpl(x, w, b, ep);
}

torch::Tensor geluTanh(const torch::Tensor& x) {
  if (!fastPathsEnabled() || !x.device().is_cpu() || x.scalar_type() != torch::kFloat || x.dim() < 1)
    return at::gelu(x, "tanh");
  auto y = x.contiguous().clone();
  const int64_t n = y.size(-1), rows = n > 0 ? y.numel() / n : 0;
  float* yp = y.data_ptr<float>();
  at::parallel_for(0, rows, std::max<int64_t>(1, detail::kElementwiseGrain / std::max<int64_t>(1, n)),
                   [&](int64_t r0, int64_t r1) { detail::geluColumns(yp + r0 * n, n, r1 - r0, 0, n); });
  return y;
}

}  // namespace td::engine::model::ops
