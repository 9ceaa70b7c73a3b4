// The raw float kernels of the inference fast paths: the packed-weight GEMM, short attentions,
// LayerNorm + adaLN modulation, gated residuals, GELU(tanh). Written with GCC vector types or for the
// compiler to vectorise (omp simd, sizes as template constants); each entry point is compiled for
// AVX-512, AVX2 + FMA and (except the GEMM) the baseline, and picked by the CPU's features.
#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "engine/model/fast_kernels.hpp"
#include "engine/model/fast_ops.hpp"

// The vector helpers below are internal inline functions: the ABI note GCC gives for vector arguments
// does not concern them.
#pragma GCC diagnostic ignored "-Wpsabi"

#define TD_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define TD_INLINE inline __attribute__((always_inline))

namespace td::engine::model::ops {

namespace {
// e^x in float: 2^(x·log2 e) split into 2^n · 2^f with |f| ≤ 1/2 and a degree-6 polynomial for 2^f
// (relative error ≈ 2e-7); x is clamped to [-87, 88], so e^-inf is 1.6e-38, not 0.
TD_INLINE float expApprox(float x) {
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

// 0.5·x·(1 + tanh(√(2/π)(x + 0.044715 x³))) = x·sigmoid(2√(2/π)(x + 0.044715 x³)).
TD_INLINE float geluTanhScalar(float x) {
  constexpr float a = 1.5957691216057308f, c = 0.0713548162726009f;
  return x / (1.f + expApprox(-x * (a + c * x * x)));
}

// GCC's generic float vectors, 8 and 16 lanes: ymm / zmm registers in the AVX-512 clone, ymm (pairs)
// in the AVX2 one, SSE registers in the baseline. The helpers take either.
typedef float v4f __attribute__((vector_size(16)));
typedef float v8f __attribute__((vector_size(32)));
typedef float v16f __attribute__((vector_size(64)));
template <typename V> struct VecInt;
template <> struct VecInt<v8f> { typedef int32_t type __attribute__((vector_size(32))); };
template <> struct VecInt<v16f> { typedef int32_t type __attribute__((vector_size(64))); };
template <typename V> constexpr int kLanes = sizeof(V) / sizeof(float);
template <typename V> TD_INLINE V loadv(const float* p) {  // unaligned
  V x;
  std::memcpy(&x, p, sizeof x);
  return x;
}
template <typename V> TD_INLINE void storev(float* p, V x) { std::memcpy(p, &x, sizeof x); }
// A broadcast. (GCC 12 keeps the + 0, an add before the broadcast; the forms it folds, x - V{} or a
// braced list, it builds lane by lane with masked broadcasts in the AVX-512 clone: 3x slower here.)
template <typename V> TD_INLINE V splatv(float x) { return V{} + x; }
template <typename V> TD_INLINE V maxv(V a, V b) { return a > b ? a : b; }
template <typename V> TD_INLINE V minv(V a, V b) { return a < b ? a : b; }
// Horizontal max and sum by halving (log2(lanes) vector steps, not a scalar loop over the lanes).
TD_INLINE v4f halves(v8f x, bool hi) {
  return hi ? __builtin_shufflevector(x, x, 4, 5, 6, 7) : __builtin_shufflevector(x, x, 0, 1, 2, 3);
}
TD_INLINE v8f halves(v16f x, bool hi) {
  return hi ? __builtin_shufflevector(x, x, 8, 9, 10, 11, 12, 13, 14, 15)
            : __builtin_shufflevector(x, x, 0, 1, 2, 3, 4, 5, 6, 7);
}
TD_INLINE float hmaxv(v4f x) { return std::max(std::max(x[0], x[1]), std::max(x[2], x[3])); }
TD_INLINE float hsumv(v4f x) { return (x[0] + x[2]) + (x[1] + x[3]); }
template <typename V> TD_INLINE float hmaxv(V x) { return hmaxv(maxv(halves(x, false), halves(x, true))); }
template <typename V> TD_INLINE float hsumv(V x) { return hsumv(halves(x, false) + halves(x, true)); }
// expApprox on every lane.
template <typename V> TD_INLINE V expv(V x) {
  using VI = typename VecInt<V>::type;
  x = minv(maxv(x, splatv<V>(-87.f)), splatv<V>(88.f));
  const V t = x * 1.44269504088896341f;
  const V n = (t + 12582912.f) - 12582912.f;
  const V f = (t - n) * 0.693147180559945309f;
  const V p =
      1.f + f * (1.f + f * (0.5f + f * (1.f / 6 + f * (1.f / 24 + f * (1.f / 120 + f * (1.f / 720))))));
  const VI bits = (__builtin_convertvector(n, VI) + 127) << 23;
  V scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

// Attention operands as raw pointers and element strides: q [B, Lq, H, d], k/v [Bk, H, Lk, d] (batch
// stride 0 when one set of keys serves the whole batch), out [B, Lq, H·d], probs [B, H, Lq, Lk] or null.
struct AttnArgs {
  const float *q, *k, *v;
  float *out, *probs;
  int64_t qs0, qs1, qs2, ks0, ks1, ks2, vs0, vs1, vs2;
  int64_t B, Lq, H, d, Lk;
  float scale;
};

constexpr int64_t kMaxKeyElems = 4096;  // Lk·d: the scaled, transposed keys live on the stack

// The keys of one (batch, head), scaled and transposed: kT[e·Lk + j] = k[j, e] · scale. Inlined with the
// callers' sizes, so the register kernel's loops keep their constant trip counts.
TD_INLINE void scaledKeysT(const AttnArgs& a, const float* k, int64_t d, int64_t Lk, float* kT) {
  for (int64_t j = 0; j < Lk; ++j)
    for (int64_t e = 0; e < d; ++e) kT[e * Lk + j] = k[j * a.ks2 + e] * a.scale;
}

// Head h for batch rows [b0, b1), any head size and key count: the keys, scaled and transposed to
// [d, Lk], are built once per batch row (once for the whole range when they are shared); each query row
// then takes its scores as a vectorised sweep over the keys, a softmax, and the weighted sum of values.
TD_INLINE void attendHeadGeneral(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  const int64_t d = a.d, Lk = a.Lk, C = a.H * d;
  alignas(64) float kT[kMaxKeyElems];
  alignas(64) float s[kMaxKeyElems];
  for (int64_t b = b0; b < b1; ++b) {
    const float* k = a.k + b * a.ks0 + h * a.ks1;
    const float* v = a.v + b * a.vs0 + h * a.vs1;
    if (b == b0 || a.ks0 != 0) scaledKeysT(a, k, d, Lk, kT);
    for (int64_t i = 0; i < a.Lq; ++i) {
      const float* qi = a.q + b * a.qs0 + i * a.qs1 + h * a.qs2;
#pragma omp simd
      for (int64_t j = 0; j < Lk; ++j) s[j] = qi[0] * kT[j];
      for (int64_t e = 1; e < d; ++e) {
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
#pragma omp simd
      for (int64_t j = 0; j < Lk; ++j) s[j] *= inv;
      if (a.probs) std::memcpy(a.probs + ((b * a.H + h) * a.Lq + i) * Lk, s, sizeof(float) * Lk);
      float* oi = a.out + (b * a.Lq + i) * C + h * d;
      for (int64_t e = 0; e < d; ++e) oi[e] = 0.f;
      for (int64_t j = 0; j < Lk; ++j) {
        const float w = s[j];
        const float* vj = v + j * a.vs2;
#pragma omp simd
        for (int64_t e = 0; e < d; ++e) oi[e] += w * vj[e];
      }
    }
  }
}

// RR query rows of one (batch, head) against its scaled, transposed keys kT [D, LK] and values v: the
// rows' scores (RR × LK/W vectors) and outputs stay in registers, and each key and value vector loaded
// serves all RR rows. q/out/probs: the first row's pointers, rows a.qs1 / H·D / LK floats apart.
template <int D, int LK, int RR>
TD_INLINE void attendRowsVec(const AttnArgs& a, const float* kT, const float* v, const float* q, float* out,
                             float* probs) {
  using VS = std::conditional_t<LK % 16 == 0, v16f, v8f>;  // score vectors
  using VO = std::conditional_t<D % 16 == 0, v16f, v8f>;   // output vectors
  constexpr int WS = kLanes<VS>, WO = kLanes<VO>, NV = LK / WS, ND = D / WO;
  const int64_t C = a.H * D;
  VS S[RR][NV];
  for (int r = 0; r < RR; ++r)
    for (int u = 0; u < NV; ++u) S[r][u] = VS{};
  for (int e = 0; e < D; ++e) {
    VS kv[NV];
    for (int u = 0; u < NV; ++u) kv[u] = loadv<VS>(kT + e * LK + WS * u);
    for (int r = 0; r < RR; ++r) {
      const VS qe = splatv<VS>(q[r * a.qs1 + e]);
      for (int u = 0; u < NV; ++u) S[r][u] += qe * kv[u];
    }
  }
  alignas(64) float w[RR][LK];
  for (int r = 0; r < RR; ++r) {
    VS m = S[r][0];
    for (int u = 1; u < NV; ++u) m = maxv(m, S[r][u]);
    const VS mx = splatv<VS>(hmaxv(m));
    VS sum = VS{};
    for (int u = 0; u < NV; ++u) {
      S[r][u] = expv(S[r][u] - mx);
      sum += S[r][u];
    }
    const VS inv = splatv<VS>(1.f / hsumv(sum));
    for (int u = 0; u < NV; ++u) storev(w[r] + WS * u, S[r][u] * inv);
    if (probs) std::memcpy(probs + r * LK, w[r], sizeof w[r]);
  }
  VO acc[RR][ND];
  for (int r = 0; r < RR; ++r)
    for (int u = 0; u < ND; ++u) acc[r][u] = VO{};
  for (int j = 0; j < LK; ++j) {
    VO vv[ND];
    for (int u = 0; u < ND; ++u) vv[u] = loadv<VO>(v + j * a.vs2 + WO * u);
    for (int r = 0; r < RR; ++r) {
      const VO wj = splatv<VO>(w[r][j]);
      for (int u = 0; u < ND; ++u) acc[r][u] += wj * vv[u];
    }
  }
  for (int r = 0; r < RR; ++r)
    for (int u = 0; u < ND; ++u) storev(out + r * C + WO * u, acc[r][u]);
}

// attendHead for head sizes and key counts that are multiples of 8, both fixed: the query rows of a
// batch row in blocks of RR (enough independent FMA chains even with 8 keys), the rest one by one.
template <int D, int LK>
TD_INLINE void attendHeadVec(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  static_assert(D % 8 == 0 && D <= 64 && LK % 8 == 0 && D * LK <= kMaxKeyElems, "vector attention sizes");
  constexpr int RR = LK % 16 == 0 ? 4 : 8;
  const int64_t C = a.H * D;
  alignas(64) float kT[D * LK];
  for (int64_t b = b0; b < b1; ++b) {
    const float* k = a.k + b * a.ks0 + h * a.ks1;
    const float* v = a.v + b * a.vs0 + h * a.vs1;
    if (b == b0 || a.ks0 != 0) scaledKeysT(a, k, D, LK, kT);
    const float* q = a.q + b * a.qs0 + h * a.qs2;
    float* out = a.out + b * a.Lq * C + h * D;
    float* probs = a.probs ? a.probs + (b * a.H + h) * a.Lq * LK : nullptr;
    int64_t i = 0;
    for (; i + RR <= a.Lq; i += RR)
      attendRowsVec<D, LK, RR>(a, kT, v, q + i * a.qs1, out + i * C, probs ? probs + i * LK : nullptr);
    for (; i < a.Lq; ++i)
      attendRowsVec<D, LK, 1>(a, kT, v, q + i * a.qs1, out + i * C, probs ? probs + i * LK : nullptr);
  }
}

// Head sizes and key counts of the presets (d = 8, 16, 32; 8 waypoints, 16 or 64 Q_BEV queries) take
// the register kernel; anything else the general one.
template <int D>
TD_INLINE void attendHeadD(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  switch (a.Lk) {
    case 8: attendHeadVec<D, 8>(a, h, b0, b1); break;
    case 16: attendHeadVec<D, 16>(a, h, b0, b1); break;
    case 64: attendHeadVec<D, 64>(a, h, b0, b1); break;
    default: attendHeadGeneral(a, h, b0, b1); break;
  }
}

TD_CLONES void attendHeads(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  switch (a.d) {
    case 8: attendHeadD<8>(a, h, b0, b1); break;
    case 16: attendHeadD<16>(a, h, b0, b1); break;
    case 32: attendHeadD<32>(a, h, b0, b1); break;
    default: attendHeadGeneral(a, h, b0, b1); break;
  }
}

// The packed GEMM's micro-kernel: MR rows of C times one 32-column panel, accumulated over k in
// registers (MR x 2 16-float vectors: zmm registers in the AVX-512 build, ymm pairs in the AVX2 one).
// nc < 32 (the last panel) goes through a stack tile so nothing beyond column n is touched.
// next: the panel after this one, prefetched into cache along the k loop (gemmTile: null for none). The first row
// block of each panel does it, so the next panel's weights arrive from memory while the other blocks
// compute on this one.
template <int MR, bool Prefetch>
TD_INLINE void gemmTileP(const float* a, int64_t lda, const float* bp, int64_t k, float* c, int64_t ldc,
                         int64_t nc, const float* next) {
  alignas(64) float tile[MR][32];
  float* cp = c;
  int64_t ld = ldc;
  if (nc < 32) {
    for (int r = 0; r < MR; ++r)
      for (int j = 0; j < 32; ++j) tile[r][j] = j < nc ? c[r * ldc + j] : 0.f;
    cp = &tile[0][0];
    ld = 32;
  }
  v16f acc[MR][2];
  for (int r = 0; r < MR; ++r) {
    acc[r][0] = loadv<v16f>(cp + r * ld);
    acc[r][1] = loadv<v16f>(cp + r * ld + 16);
  }
  for (int64_t e = 0; e < k; ++e) {
    if constexpr (Prefetch) {  // the two cache lines of row e of the next panel
      __builtin_prefetch(next + e * 32);
      __builtin_prefetch(next + e * 32 + 16);
    }
    const v16f b0 = loadv<v16f>(bp + e * 32), b1 = loadv<v16f>(bp + e * 32 + 16);
    for (int r = 0; r < MR; ++r) {
      const v16f x = splatv<v16f>(a[r * lda + e]);
      acc[r][0] += x * b0;
      acc[r][1] += x * b1;
    }
  }
  for (int r = 0; r < MR; ++r) {
    storev(cp + r * ld, acc[r][0]);
    storev(cp + r * ld + 16, acc[r][1]);
  }
  if (nc < 32)
    for (int r = 0; r < MR; ++r)
      for (int j = 0; j < nc; ++j) c[r * ldc + j] = tile[r][j];
}

template <int MR>
TD_INLINE void gemmTile(const float* a, int64_t lda, const float* bp, int64_t k, float* c, int64_t ldc, int64_t nc,
                        const float* next) {
  if (next)
    gemmTileP<MR, true>(a, lda, bp, k, c, ldc, nc, next);
  else
    gemmTileP<MR, false>(a, lda, bp, k, c, ldc, nc, nullptr);
}

// Rows in blocks of MR (the register budget of the ISA), then one block of the remaining rows.
template <int MR>
TD_INLINE void gemmPanels(const float* a, int64_t m, int64_t lda, const float* packed, int64_t k, int64_t n,
                          int64_t p0, int64_t p1, float* c, int64_t ldc) {
  for (int64_t p = p0; p < p1; ++p) {
    const float* bp = packed + p * k * 32;
    const int64_t nc = std::min<int64_t>(32, n - p * 32);
    float* cp = c + p * 32;
    // Only where the panel serves several row blocks: a single block is too short to hide the
    // prefetches (one 8-row product measured slower with them).
    const float* next = p + 1 < p1 && m > MR ? bp + k * 32 : nullptr;
    int64_t r = 0;
    for (; r + MR <= m; r += MR) gemmTile<MR>(a + r * lda, lda, bp, k, cp + r * ldc, ldc, nc, r == 0 ? next : nullptr);
    const int64_t rest = m - r;
    const float* ar = a + r * lda;
    float* cr = cp + r * ldc;
    const float* nr = r == 0 ? next : nullptr;
    switch (rest) {
      case 0: break;
      case 1: gemmTile<1>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      case 2: gemmTile<2>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      case 3: if constexpr (MR > 3) gemmTile<3>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      case 4: if constexpr (MR > 4) gemmTile<4>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      case 5: if constexpr (MR > 5) gemmTile<5>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      case 6: if constexpr (MR > 6) gemmTile<6>(ar, lda, bp, k, cr, ldc, nc, nr); break;
      default: if constexpr (MR > 7) gemmTile<7>(ar, lda, bp, k, cr, ldc, nc, nr); break;
    }
  }
}

__attribute__((target("arch=x86-64-v4"))) void packedGemmAvx512(const float* a, int64_t m, int64_t lda,
                                                                 const float* packed, int64_t k, int64_t n,
                                                                 int64_t p0, int64_t p1, float* c, int64_t ldc) {
  gemmPanels<8>(a, m, lda, packed, k, n, p0, p1, c, ldc);
}

__attribute__((target("arch=x86-64-v3"))) void packedGemmAvx2(const float* a, int64_t m, int64_t lda,
                                                              const float* packed, int64_t k, int64_t n,
                                                              int64_t p0, int64_t p1, float* c, int64_t ldc) {
  gemmPanels<3>(a, m, lda, packed, k, n, p0, p1, c, ldc);
}

// The packed GEMM's instruction set: the best the CPU has; TD_GEMM_ISA=avx2 holds it to AVX2 (the
// tests run that kernel too on AVX-512 machines).
enum class GemmIsa { None, Avx2, Avx512 };
GemmIsa gemmIsa() {
  static const GemmIsa isa = [] {
    __builtin_cpu_init();
    const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
                        __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq");
    const char* e = std::getenv("TD_GEMM_ISA");
    if (avx512 && !(e && std::strcmp(e, "avx2") == 0)) return GemmIsa::Avx512;
    return avx2 ? GemmIsa::Avx2 : GemmIsa::None;
  }();
  return isa;
}
}  // namespace

namespace detail {

void packWeight(const float* w, int64_t ldw, int64_t n, int64_t k, float* packed) {
  for (int64_t p = 0; p < packedPanels(n); ++p)
    for (int64_t e = 0; e < k; ++e)
      for (int64_t j = 0; j < kPanel; ++j) {
        const int64_t col = p * kPanel + j;
        packed[(p * k + e) * kPanel + j] = col < n ? w[col * ldw + e] : 0.f;
      }
}

bool packedGemmAvailable() { return gemmIsa() != GemmIsa::None; }

}  // namespace detail

const char* packedGemmIsa() {
  switch (detail::gemmIsaValue()) {
    case 2: return "avx512";
    case 1: return "avx2";
    default: return "none";
  }
}

namespace detail {

int gemmIsaValue() { return static_cast<int>(gemmIsa()); }

void packedGemm(const float* a, int64_t m, int64_t lda, const float* packed, int64_t k, int64_t n, int64_t p0,
                int64_t p1, float* c, int64_t ldc) {
  switch (gemmIsa()) {
    case GemmIsa::Avx512: packedGemmAvx512(a, m, lda, packed, k, n, p0, p1, c, ldc); break;
    case GemmIsa::Avx2: packedGemmAvx2(a, m, lda, packed, k, n, p0, p1, c, ldc); break;
    case GemmIsa::None: TORCH_CHECK(false, "packedGemm: this CPU has neither AVX2 with FMA nor AVX-512");
  }
}

TD_CLONES void geluColumns(float* y, int64_t ld, int64_t rows, int64_t c0, int64_t c1) {
  for (int64_t r = 0; r < rows; ++r) {
    float* yr = y + r * ld;
#pragma omp simd
    for (int64_t c = c0; c < c1; ++c) yr[c] = geluTanhScalar(yr[c]);
  }
}

TD_CLONES void gatedAddColumns(float* out, const float* y, const float* z, int64_t ld, const float* g, int64_t gs0,
                               int64_t L, int64_t r0, int64_t r1, int64_t c0, int64_t c1) {
  for (int64_t r = r0; r < r1; ++r) {
    const float* gr = g + (r / L) * gs0;
    float* o = out + r * ld;
    const float *yr = y + r * ld, *zr = z + r * ld;
#pragma omp simd
    for (int64_t c = c0; c < c1; ++c) o[c] = zr[c] + gr[c] * yr[c];
  }
}

TD_CLONES void normModulateRows(const float* x, float* y, int64_t C, int64_t L, const float* shift,
                                const float* scale, int64_t ms0, float eps, int64_t r0, int64_t r1) {
  for (int64_t r = r0; r < r1; ++r) {
    const float* xr = x + r * C;
    float* yr = y + r * C;
    const float* sh = shift + (r / L) * ms0;
    const float* sc = scale + (r / L) * ms0;
    float sum = 0.f;
#pragma omp simd reduction(+ : sum)
    for (int64_t c = 0; c < C; ++c) sum += xr[c];
    const float mean = sum / float(C);
    float sq = 0.f;
#pragma omp simd reduction(+ : sq)
    for (int64_t c = 0; c < C; ++c) sq += (xr[c] - mean) * (xr[c] - mean);
    const float rstd = 1.f / std::sqrt(sq / float(C) + eps);
#pragma omp simd
    for (int64_t c = 0; c < C; ++c) yr[c] = (xr[c] - mean) * rstd * (1.f + sc[c]) + sh[c];
  }
}

}  // namespace detail

bool smallAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (!fastPathsEnabled()) return false;
  if (q.dim() != 4 || k.dim() != 4 || v.dim() != 4) return false;
  for (const auto* t : {&q, &k, &v})
    if (!t->device().is_cpu() || t->scalar_type() != torch::kFloat || t->stride(3) != 1) return false;
  const int64_t B = q.size(0), H = q.size(2), d = q.size(3), Lk = k.size(2);
  return (k.size(0) == B || k.size(0) == 1) && k.sizes() == v.sizes() && k.size(1) == H && k.size(3) == d &&
         Lk * d <= kMaxKeyElems && Lk > 0;
}

torch::Tensor smallAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                             double scale, torch::Tensor* probs) {
  TORCH_CHECK(smallAttentionApplies(q, k, v), "smallAttention: unsupported inputs q ", q.sizes(), " k ",
              k.sizes(), " v ", v.sizes());
  AttnArgs a{};
  a.B = q.size(0), a.Lq = q.size(1), a.H = q.size(2), a.d = q.size(3), a.Lk = k.size(2);
  const bool shared = k.size(0) == 1 && a.B > 1;
  auto out = torch::empty({a.B, a.Lq, a.H * a.d}, q.options());
  if (probs) {
    *probs = torch::empty({a.B, a.H, a.Lq, a.Lk}, q.options());
    a.probs = probs->data_ptr<float>();
  }
  a.q = q.data_ptr<float>(), a.k = k.data_ptr<float>(), a.v = v.data_ptr<float>(), a.out = out.data_ptr<float>();
  a.qs0 = q.stride(0), a.qs1 = q.stride(1), a.qs2 = q.stride(2);
  a.ks0 = shared ? 0 : k.stride(0), a.ks1 = k.stride(1), a.ks2 = k.stride(2);
  a.vs0 = shared ? 0 : v.stride(0), a.vs1 = v.stride(1), a.vs2 = v.stride(2);
  a.scale = static_cast<float>(scale);
  // Tasks: (head, batch rows). Shared keys: one task per head over the whole batch, so each head's keys
  // are transposed once; otherwise one task per (batch, head). Below 128 k multiply-adds per chunk the
  // work stays on this thread (the `small` DiT's attentions at K = 10, ≈ 10-20 k per head, lost 12 % of
  // the loop to the fork/join at a 32 k grain; results.md "Session 4").
  const int64_t rowsPerTask = shared ? a.B : 1, batchChunks = (a.B + rowsPerTask - 1) / rowsPerTask;
  const int64_t tasks = batchChunks * a.H, work = rowsPerTask * a.Lq * a.Lk * a.d;
  const int64_t grain = std::max<int64_t>(1, 131072 / std::max<int64_t>(1, work));
  at::parallel_for(0, tasks, grain, [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t h = t % a.H, b0 = (t / a.H) * rowsPerTask;
      attendHeads(a, h, b0, std::min(a.B, b0 + rowsPerTask));
    }
  });
  return out;
}

namespace {
// [B, L, C] with unit strides inside each batch row, float, on the CPU: the raw kernels' layout.
bool rowMajor3(const torch::Tensor& t) {
  return t.dim() == 3 && t.device().is_cpu() && t.scalar_type() == torch::kFloat && t.is_contiguous();
}
// A modulation or gate [B or 1, C] for x [B, L, C]: unit column stride.
bool modRows(const torch::Tensor& m, const torch::Tensor& x) {
  return m.dim() == 2 && m.device().is_cpu() && m.scalar_type() == torch::kFloat && m.size(1) == x.size(2) &&
         (m.size(0) == 1 || m.size(0) == x.size(0)) && m.stride(1) == 1;
}
}  // namespace

torch::Tensor gatedAdd(const torch::Tensor& z, const torch::Tensor& gate, const torch::Tensor& y) {
  if (!fastPathsEnabled() || !rowMajor3(z) || !rowMajor3(y) || z.sizes() != y.sizes() || !modRows(gate, z))
    return z + gate.unsqueeze(1) * y;
  auto out = torch::empty_like(y);
  const int64_t L = z.size(1), C = z.size(2), rows = z.size(0) * L;
  const int64_t gs0 = gate.size(0) == 1 ? 0 : gate.stride(0);
  float* op = out.data_ptr<float>();
  const float *yp = y.data_ptr<float>(), *zp = z.data_ptr<float>(), *gp = gate.data_ptr<float>();
  at::parallel_for(0, rows, std::max<int64_t>(1, detail::kElementwiseGrain / std::max<int64_t>(1, C)),
                   [&](int64_t r0, int64_t r1) { detail::gatedAddColumns(op, yp, zp, C, gp, gs0, L, r0, r1, 0, C); });
  return out;
}

torch::Tensor normModulate(const torch::Tensor& x, const torch::Tensor& shift, const torch::Tensor& scale,
                           double eps) {
  if (!fastPathsEnabled() || !rowMajor3(x) || !modRows(shift, x) || !modRows(scale, x) ||
      shift.size(0) != scale.size(0) || shift.stride(0) != scale.stride(0)) {
    auto n = torch::layer_norm(x, {x.size(-1)}, {}, {}, eps);
    return n * (1 + scale.unsqueeze(1)) + shift.unsqueeze(1);
  }
  auto y = torch::empty_like(x);
  const int64_t L = x.size(1), C = x.size(2), rows = x.size(0) * L;
  const int64_t ms0 = shift.size(0) == 1 ? 0 : shift.stride(0);
  const float *xp = x.data_ptr<float>(), *sp = shift.data_ptr<float>(), *cp = scale.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  at::parallel_for(0, rows, std::max<int64_t>(1, detail::kElementwiseGrain / std::max<int64_t>(1, C)), [&](int64_t r0, int64_t r1) {
    detail::normModulateRows(xp, yp, C, L, sp, cp, ms0, float(eps), r0, r1);
  });
  return y;
}

}  // namespace td::engine::model::ops
