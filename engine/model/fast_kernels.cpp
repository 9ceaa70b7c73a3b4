// The raw float kernels of the inference fast paths: the packed-weight GEMM (float and bf16), short and
// long attentions, LayerNorm + adaLN modulation, gated residuals, GELU(tanh) (the encoder's CNN-side ones
// are in fast_backbone.cpp). Written with GCC vector types or for the
// compiler to vectorise (omp simd, sizes as template constants); each entry point is compiled for
// AVX-512, AVX2 + FMA and (except the GEMM) the baseline, and picked by the CPU's features.
#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <type_traits>
#include <vector>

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

TD_INLINE float bitsToFloat(uint32_t b) {
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}
// float -> bfloat16 bits as VCVTNEPS2BF16 converts: to nearest, ties to even; zeros and denormals to a
// zero of their sign; a NaN to a quiet NaN (written as selects, so the row conversion vectorises).
TD_INLINE uint16_t bf16RoundBits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  const uint32_t rounded = (b + 0x7fffu + ((b >> 16) & 1u)) >> 16;
  const uint32_t nan = (b >> 16) | 0x40u, zero = (b >> 16) & 0x8000u;
  const uint32_t mag = b & 0x7fffffffu;
  return static_cast<uint16_t>(mag > 0x7f800000u ? nan : (b & 0x7f800000u) == 0 ? zero : rounded);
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
template <> struct VecInt<v4f> { typedef int32_t type __attribute__((vector_size(16))); };
template <> struct VecInt<v8f> { typedef int32_t type __attribute__((vector_size(32))); };
template <> struct VecInt<v16f> { typedef int32_t type __attribute__((vector_size(64))); };
template <typename V> struct VecUint;
template <> struct VecUint<v8f> { typedef uint32_t type __attribute__((vector_size(32))); };
template <> struct VecUint<v16f> { typedef uint32_t type __attribute__((vector_size(64))); };
template <typename V> constexpr int kLanes = sizeof(V) / sizeof(float);
template <typename V> TD_INLINE V loadv(const void* p) {  // unaligned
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

// s[0, n) = softmax(s[0, n)) in place: max-subtracted, expApprox, normalised.
TD_INLINE void softmaxRow(float* s, int64_t n) {
  float mx = s[0];
#pragma omp simd reduction(max : mx)
  for (int64_t j = 1; j < n; ++j) mx = std::max(mx, s[j]);
  float sum = 0.f;
#pragma omp simd reduction(+ : sum)
  for (int64_t j = 0; j < n; ++j) {
    s[j] = expApprox(s[j] - mx);
    sum += s[j];
  }
  const float inv = 1.f / sum;
#pragma omp simd
  for (int64_t j = 0; j < n; ++j) s[j] *= inv;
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
      softmaxRow(s, Lk);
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

// The widest vector of at most W lanes whose lane count divides n (n a multiple of 4): the ISA's registers
// (W = 16 AVX-512, 8 AVX2, 4 the baseline), never wider. (A 16-float vector in an AVX2 function is a ymm
// pair to GCC 12, built through the stack: this kernel ran 25x slower so.)
template <int W, int n>
using VecFor = std::conditional_t<W >= 16 && n % 16 == 0, v16f, std::conditional_t<W >= 8 && n % 8 == 0, v8f, v4f>>;

// RR query rows of one (batch, head) against its scaled, transposed keys kT [D, LK] and values v: the
// rows' scores (RR × LK/lanes vectors) and outputs stay in registers, and each key and value vector
// loaded serves all RR rows. q/out/probs: the first row's pointers, rows a.qs1 / H·D / LK floats apart.
template <int W, int D, int LK, int RR>
TD_INLINE void attendRowsVec(const AttnArgs& a, const float* kT, const float* v, const float* q, float* out,
                             float* probs) {
  using VS = VecFor<W, LK>;  // score vectors
  using VO = VecFor<W, D>;   // output vectors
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

// attendHead for head sizes and key counts that are multiples of 8, both fixed, with vectors of at most
// W lanes: the query rows of a batch row in blocks of RR (enough independent FMA chains even with 8
// keys, as many as the ISA's registers hold: 32 with AVX-512, 16 below), the rest one by one.
template <int W, int D, int LK>
TD_INLINE void attendHeadVec(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  static_assert(D % 8 == 0 && D <= 64 && LK % 8 == 0 && D * LK <= kMaxKeyElems, "vector attention sizes");
  constexpr int NS = LK / kLanes<VecFor<W, LK>>, NO = D / kLanes<VecFor<W, D>>;
  constexpr int RR = W >= 16 ? (LK % 16 == 0 ? 4 : 8) : std::max(1, std::min(8, 8 / std::max(NS, NO)));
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
      attendRowsVec<W, D, LK, RR>(a, kT, v, q + i * a.qs1, out + i * C, probs ? probs + i * LK : nullptr);
    for (; i < a.Lq; ++i)
      attendRowsVec<W, D, LK, 1>(a, kT, v, q + i * a.qs1, out + i * C, probs ? probs + i * LK : nullptr);
  }
}

// Head sizes and key counts of the presets (d = 8, 16, 32; 8 waypoints, 16 or 64 Q_BEV queries) take
// the register kernel; anything else the general one.
template <int W, int D>
TD_INLINE void attendHeadD(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  switch (a.Lk) {
    case 8: attendHeadVec<W, D, 8>(a, h, b0, b1); break;
    case 16: attendHeadVec<W, D, 16>(a, h, b0, b1); break;
    case 64: attendHeadVec<W, D, 64>(a, h, b0, b1); break;
    default: attendHeadGeneral(a, h, b0, b1); break;
  }
}

template <int W>
TD_INLINE void attendHeadsW(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  switch (a.d) {
    case 8: attendHeadD<W, 8>(a, h, b0, b1); break;
    case 16: attendHeadD<W, 16>(a, h, b0, b1); break;
    case 32: attendHeadD<W, 32>(a, h, b0, b1); break;
    default: attendHeadGeneral(a, h, b0, b1); break;
  }
}

// One copy per ISA with its own vector width, picked as the packed GEMM's kernel is (gemmIsa(), so
// TD_GEMM_ISA=avx2 holds both to AVX2).
__attribute__((target("arch=x86-64-v4"))) void attendHeadsAvx512(const AttnArgs& a, int64_t h, int64_t b0,
                                                                  int64_t b1) {
  attendHeadsW<16>(a, h, b0, b1);
}
__attribute__((target("arch=x86-64-v3"))) void attendHeadsAvx2(const AttnArgs& a, int64_t h, int64_t b0,
                                                               int64_t b1) {
  attendHeadsW<8>(a, h, b0, b1);
}
void attendHeadsBaseline(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) { attendHeadsW<4>(a, h, b0, b1); }

enum class GemmIsa { None, Avx2, Avx512 };
GemmIsa gemmIsa();

void attendHeads(const AttnArgs& a, int64_t h, int64_t b0, int64_t b1) {
  switch (gemmIsa()) {
    case GemmIsa::Avx512: attendHeadsAvx512(a, h, b0, b1); break;
    case GemmIsa::Avx2: attendHeadsAvx2(a, h, b0, b1); break;
    case GemmIsa::None: attendHeadsBaseline(a, h, b0, b1); break;
  }
}

// ---- The packed GEMMs ----------------------------------------------------------------------------------
// C[:, panels] += A · Wᵀ on one 32-column panel of W at a time, MR rows of C at a time, the MR x 32 tile
// accumulated over k in registers: MR x 2 16-float vectors (zmm) in the AVX-512 kernels, MR x 4 8-float
// ones (ymm) in the AVX2 kernels. (16-float vectors in an AVX2 function, ymm pairs to GCC 12, are built
// through the stack there: that AVX2 float kernel ran at 2 GFLOP/s.) A tile policy gives the inner loop
// over k for one weight format:
// - TileF32: float weights [k][32] per panel, one FMA per row, column vector and k.
// - TileBf16Emulated / TileBf16Native: bfloat16 weights [ceil(k/2)][32][2] per panel and bfloat16 rows
//   of A, one k pair per step. Native runs VDPBF16PS (AVX512_BF16); Emulated widens each bf16 to a float
//   (its high half) and runs two FMAs per pair in the instruction's order, odd element first, under
//   MXCSR's DAZ and FTZ, as the instruction does. A product of two bf16 values is exact in float, so
//   both give the same bits (FastKernels.Bf16KernelsAgreeBitwiseAndSumTheRoundedProducts).
// next: the panel after this one, prefetched into cache along the k loop (null for none); the first row
// block of each panel does it, so the next panel's weights arrive while the other blocks compute.
typedef uint32_t v16u __attribute__((vector_size(64)));
using detail::kPanel;

// Prefetches the two cache lines of one k step of a panel (128 bytes in every weight format).
TD_INLINE void prefetchStep(const void* p) {
  __builtin_prefetch(p);
  __builtin_prefetch(static_cast<const char*>(p) + 64);
}

// The MR x 32 tile of C at c (row stride ldc) in acc (NV = 32 / lanes vectors a row) and back; the last
// panel's nc < 32 columns go through a zero-padded stack copy, so nothing beyond column n is touched.
template <typename V, int MR>
struct CTile {
  static constexpr int NV = kPanel / kLanes<V>;
  alignas(64) float tile[MR][kPanel];
  float* c;
  int64_t ldc, nc;
  CTile(float* c_, int64_t ldc_, int64_t nc_, V (&acc)[MR][NV]) : c(c_), ldc(ldc_), nc(nc_) {
    const float* cp = c;
    int64_t ld = ldc;
    if (nc < kPanel) {
      // Two plain loops, not one conditional copy: GCC makes that a masked load (VMASKMOVPS) in the AVX2
      // kernels, whose masked-off lanes reach past column n. The CPU suppresses faults there; qemu 7.2,
      // which runs the AVX2 kernels in ctest, does not, and one run in six crashed at a page boundary.
      for (int r = 0; r < MR; ++r) {
        for (int j = 0; j < nc; ++j) tile[r][j] = c[r * ldc + j];
        for (int j = int(nc); j < kPanel; ++j) tile[r][j] = 0.f;
      }
      cp = &tile[0][0];
      ld = kPanel;
    }
    for (int r = 0; r < MR; ++r)
      for (int u = 0; u < NV; ++u) acc[r][u] = loadv<V>(cp + r * ld + u * kLanes<V>);
  }
  void store(V (&acc)[MR][NV]) {
    const bool direct = nc >= kPanel;
    for (int r = 0; r < MR; ++r) {
      float* row = direct ? c + r * ldc : &tile[r][0];
      for (int u = 0; u < NV; ++u) storev(row + u * kLanes<V>, acc[r][u]);
      if (!direct)
        for (int j = 0; j < nc; ++j) c[r * ldc + j] = tile[r][j];
    }
  }
};

// Float weights, [k][32] a panel: one FMA per row, column vector and k.
template <typename V>
struct TileF32 {
  using Elem = float;
  static constexpr int64_t kStep = kPanel;  // weight elements per k step of a panel
  static constexpr int NV = kPanel / kLanes<V>, W = kLanes<V>;
  // A row r's element e at a[r · lda + e].
  template <int MR, bool Prefetch>
  static TD_INLINE void run(const float* a, int64_t lda, const float* bp, int64_t k, V (&acc)[MR][NV],
                            const float* next) {
    for (int64_t e = 0; e < k; ++e) {
      if constexpr (Prefetch) prefetchStep(next + e * kStep);  // row e of the next panel
      V b[NV];
      for (int u = 0; u < NV; ++u) b[u] = loadv<V>(bp + e * kStep + u * W);
      for (int r = 0; r < MR; ++r) {
        const V x = splatv<V>(a[r * lda + e]);
        for (int u = 0; u < NV; ++u) acc[r][u] += x * b[u];
      }
    }
  }
};

TD_INLINE uint32_t loadPair(const uint16_t* p) {
  uint32_t x;
  std::memcpy(&x, p, sizeof x);
  return x;
}

// bf16 weights, [ceil(k/2)][32][2] a panel, each bf16 widened to the float it is the high half of, two
// FMAs per pair, odd element first.
template <typename V>
struct TileBf16Emulated {
  using Elem = uint16_t;
  using U = typename VecUint<V>::type;
  static constexpr int64_t kStep = 2 * kPanel;  // a k pair of 32 columns
  static constexpr int NV = kPanel / kLanes<V>, W = kLanes<V>;
  // A row r's pair e at a[r · lda + 2e]; kp pairs.
  template <int MR, bool Prefetch>
  static TD_INLINE void run(const uint16_t* a, int64_t lda, const uint16_t* bp, int64_t kp, V (&acc)[MR][NV],
                            const uint16_t* next) {
    for (int64_t e = 0; e < kp; ++e) {
      if constexpr (Prefetch) prefetchStep(next + e * kStep);
      // The rows' pairs, broadcast and widened in the vector unit. (A cast between vectors of one size
      // reinterprets the bits.)
      V xh[MR], xl[MR];
      for (int r = 0; r < MR; ++r) {
        const U pr = U{} + loadPair(a + r * lda + 2 * e);
        xh[r] = (V)(pr & 0xffff0000u);
        xl[r] = (V)(pr << 16);
      }
      for (int u = 0; u < NV; ++u) {
        const U w = loadv<U>(bp + e * kStep + u * 2 * W);
        const V hi = (V)(w & 0xffff0000u), lo = (V)(w << 16);
        for (int r = 0; r < MR; ++r) {
          acc[r][u] += xh[r] * hi;
          acc[r][u] += xl[r] * lo;
        }
      }
    }
  }
};

// bf16 weights with VDPBF16PS (AVX512_BF16): 16-float vectors only.
struct TileBf16Native {
  using Elem = uint16_t;
  static constexpr int64_t kStep = 2 * kPanel;
  static constexpr int NV = 2;
  typedef short v32bh __attribute__((vector_size(64)));
  // acc + the pairwise dot products of x and w, lane by lane: VDPBF16PS. (GCC's builtin, expanded in
  // packedGemmBf16Native, whose target has AVX512_BF16; the intrinsic's wrapper cannot be inlined into
  // these generic templates.)
  static TD_INLINE v16f dot(v16f acc, v16u x, v16u w) {
    return __builtin_ia32_dpbf16ps_v16sf(acc, reinterpret_cast<v32bh>(x), reinterpret_cast<v32bh>(w));
  }
  template <int MR, bool Prefetch>
  static TD_INLINE void run(const uint16_t* a, int64_t lda, const uint16_t* bp, int64_t kp, v16f (&acc)[MR][NV],
                            const uint16_t* next) {
    for (int64_t e = 0; e < kp; ++e) {
      if constexpr (Prefetch) prefetchStep(next + e * kStep);
      const v16u u0 = loadv<v16u>(bp + e * kStep), u1 = loadv<v16u>(bp + e * kStep + 32);
      for (int r = 0; r < MR; ++r) {
        const v16u x = v16u{} + loadPair(a + r * lda + 2 * e);
        acc[r][0] = dot(acc[r][0], x, u0);
        acc[r][1] = dot(acc[r][1], x, u1);
      }
    }
  }
};

// The vector type a tile policy accumulates in.
template <typename Tile> struct TileVec;
template <typename V> struct TileVec<TileF32<V>> { using type = V; };
template <typename V> struct TileVec<TileBf16Emulated<V>> { using type = V; };
template <> struct TileVec<TileBf16Native> { using type = v16f; };

template <typename Tile, int MR>
TD_INLINE void gemmTile(const typename Tile::Elem* a, int64_t lda, const typename Tile::Elem* bp, int64_t ks,
                        float* c, int64_t ldc, int64_t nc, const typename Tile::Elem* next) {
  using V = typename TileVec<Tile>::type;
  V acc[MR][Tile::NV];
  CTile<V, MR> io(c, ldc, nc, acc);
  if (next)
    Tile::template run<MR, true>(a, lda, bp, ks, acc, next);
  else
    Tile::template run<MR, false>(a, lda, bp, ks, acc, nullptr);
  io.store(acc);
}

// Panels [p0, p1), each over the rows in blocks of MR (the register budget of the ISA), then one block of
// the remaining rows. ks: k steps of the weight format (k floats, or ceil(k / 2) bf16 pairs); a row's
// k step s starts at a + row · lda + s · (Tile::kStep / 32).
template <typename Tile, int MR>
TD_INLINE void gemmPanels(const typename Tile::Elem* a, int64_t m, int64_t lda, const typename Tile::Elem* packed,
                          int64_t ks, int64_t n, int64_t p0, int64_t p1, float* c, int64_t ldc) {
  using E = typename Tile::Elem;
  for (int64_t p = p0; p < p1; ++p) {
    const E* bp = packed + p * ks * Tile::kStep;
    const int64_t nc = std::min<int64_t>(kPanel, n - p * kPanel);
    float* cp = c + p * kPanel;
    // Only where the panel serves several row blocks: a single block is too short to hide the
    // prefetches (one 8-row product measured slower with them).
    const E* next = p + 1 < p1 && m > MR ? bp + ks * Tile::kStep : nullptr;
    int64_t r = 0;
    for (; r + MR <= m; r += MR)
      gemmTile<Tile, MR>(a + r * lda, lda, bp, ks, cp + r * ldc, ldc, nc, r == 0 ? next : nullptr);
    const int64_t rest = m - r;
    const E* ar = a + r * lda;
    float* cr = cp + r * ldc;
    const E* nr = r == 0 ? next : nullptr;
    switch (rest) {
      case 0: break;
      case 1: gemmTile<Tile, 1>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      case 2: gemmTile<Tile, 2>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      case 3: if constexpr (MR > 3) gemmTile<Tile, 3>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      case 4: if constexpr (MR > 4) gemmTile<Tile, 4>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      case 5: if constexpr (MR > 5) gemmTile<Tile, 5>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      case 6: if constexpr (MR > 6) gemmTile<Tile, 6>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
      default: if constexpr (MR > 7) gemmTile<Tile, 7>(ar, lda, bp, ks, cr, ldc, nc, nr); break;
    }
  }
}

#define TD_GEMM_ARGS(E)                                                                                        \
  const E *a, int64_t m, int64_t lda, const E *packed, int64_t ks, int64_t n, int64_t p0, int64_t p1, float *c, \
      int64_t ldc
#define TD_GEMM_PASS a, m, lda, packed, ks, n, p0, p1, c, ldc

__attribute__((target("arch=x86-64-v4"))) void packedGemmAvx512(TD_GEMM_ARGS(float)) {
  gemmPanels<TileF32<v16f>, 8>(TD_GEMM_PASS);
}
__attribute__((target("arch=x86-64-v3"))) void packedGemmAvx2(TD_GEMM_ARGS(float)) {
  gemmPanels<TileF32<v8f>, 3>(TD_GEMM_PASS);
}

// MXCSR's flush-to-zero and denormals-are-zero for the emulated bf16 kernels (what VDPBF16PS does
// whatever MXCSR says), restored afterwards.
class DenormalsAreZero {
 public:
  DenormalsAreZero() : saved_(__builtin_ia32_stmxcsr()) { __builtin_ia32_ldmxcsr(saved_ | 0x8040u); }
  ~DenormalsAreZero() { __builtin_ia32_ldmxcsr(saved_); }
  DenormalsAreZero(const DenormalsAreZero&) = delete;
  DenormalsAreZero& operator=(const DenormalsAreZero&) = delete;

 private:
  unsigned saved_;
};

__attribute__((target("arch=x86-64-v4,avx512bf16"))) void packedGemmBf16Native(TD_GEMM_ARGS(uint16_t)) {
  gemmPanels<TileBf16Native, 8>(TD_GEMM_PASS);
}
__attribute__((target("arch=x86-64-v4"))) void packedGemmBf16Avx512(TD_GEMM_ARGS(uint16_t)) {
  DenormalsAreZero daz;
  gemmPanels<TileBf16Emulated<v16f>, 8>(TD_GEMM_PASS);
}
__attribute__((target("arch=x86-64-v3"))) void packedGemmBf16Avx2(TD_GEMM_ARGS(uint16_t)) {
  DenormalsAreZero daz;
  gemmPanels<TileBf16Emulated<v8f>, 2>(TD_GEMM_PASS);  // 2 rows: 8 accumulators + the widened pairs
}
#undef TD_GEMM_ARGS
#undef TD_GEMM_PASS

// The packed GEMM's instruction set: the best the CPU has; TD_GEMM_ISA=avx2 holds it to AVX2 (the
// tests run that kernel too on AVX-512 machines). The bf16 kernel: VDPBF16PS where the CPU has
// AVX512_BF16 (and TD_GEMM_ISA does not hold it back), otherwise emulated on the float kernel's ISA.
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
bool bf16Native() {
  static const bool native = [] {
    __builtin_cpu_init();
    const char* e = std::getenv("TD_GEMM_ISA");
    return gemmIsa() == GemmIsa::Avx512 && __builtin_cpu_supports("avx512bf16") &&
           !(e && std::strcmp(e, "avx512") == 0);
  }();
  return native;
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

void packWeightT(const float* wt, int64_t ldt, int64_t n, int64_t k, float* packed) {
  for (int64_t p = 0; p < packedPanels(n); ++p) {
    const int64_t c0 = p * kPanel, nc = std::min<int64_t>(kPanel, n - c0);
    for (int64_t e = 0; e < k; ++e) {
      float* dst = packed + (p * k + e) * kPanel;
      std::memcpy(dst, wt + e * ldt + c0, sizeof(float) * nc);
      for (int64_t j = nc; j < kPanel; ++j) dst[j] = 0.f;
    }
  }
}

TD_CLONES void softmaxRows(float* s, int64_t rows, int64_t n, int64_t ld) {
  for (int64_t r = 0; r < rows; ++r) softmaxRow(s + r * ld, n);
}

uint16_t bf16Bits(float x) { return bf16RoundBits(x); }
float bf16Float(uint16_t h) { return bitsToFloat(uint32_t(h) << 16); }

void packWeightBf16(const float* w, int64_t ldw, int64_t n, int64_t k, uint16_t* packed) {
  const int64_t kp = bf16Pairs(k);
  for (int64_t p = 0; p < packedPanels(n); ++p)
    for (int64_t e = 0; e < kp; ++e)
      for (int64_t j = 0; j < kPanel; ++j)
        for (int64_t h = 0; h < 2; ++h) {
          const int64_t col = p * kPanel + j, i = 2 * e + h;
          packed[((p * kp + e) * kPanel + j) * 2 + h] = col < n && i < k ? bf16RoundBits(w[col * ldw + i]) : 0;
        }
}

TD_CLONES void toBf16Rows(const float* a, int64_t m, int64_t lda, int64_t k, uint16_t* out, int64_t ldo) {
  for (int64_t r = 0; r < m; ++r) {
    const float* ar = a + r * lda;
    uint16_t* o = out + r * ldo;
#pragma omp simd
    for (int64_t i = 0; i < k; ++i) o[i] = bf16RoundBits(ar[i]);
    for (int64_t i = k; i < ldo; ++i) o[i] = 0;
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

const char* bf16GemmKernel() {
  switch (detail::bf16IsaValue()) {
    case 3: return "avx512_bf16";
    case 2: return "avx512-emulated";
    case 1: return "avx2-emulated";
    default: return "none";
  }
}

namespace detail {

int gemmIsaValue() { return static_cast<int>(gemmIsa()); }
int bf16IsaValue() { return bf16Native() ? 3 : gemmIsaValue(); }

void packedGemm(const float* a, int64_t m, int64_t lda, const float* packed, int64_t k, int64_t n, int64_t p0,
                int64_t p1, float* c, int64_t ldc, int isa) {
  TORCH_CHECK(gemmIsa() != GemmIsa::None, "packedGemm: this CPU has neither AVX2 with FMA nor AVX-512");
  if (isa < 0) isa = gemmIsaValue();
  TORCH_CHECK(isa >= 1 && isa <= gemmIsaValue(), "packedGemm: kernel ", isa, " is not available on this CPU");
  if (isa == 2)
    packedGemmAvx512(a, m, lda, packed, k, n, p0, p1, c, ldc);
  else
    packedGemmAvx2(a, m, lda, packed, k, n, p0, p1, c, ldc);
}

void packedGemmBf16(const uint16_t* a, int64_t m, int64_t lda, const uint16_t* packed, int64_t kp, int64_t n,
                    int64_t p0, int64_t p1, float* c, int64_t ldc, int isa) {
  if (isa < 0) isa = bf16IsaValue();
  TORCH_CHECK(isa >= 1 && isa <= bf16IsaValue(), "packedGemmBf16: kernel ", isa, " is not available on this CPU");
  switch (isa) {
    case 3: packedGemmBf16Native(a, m, lda, packed, kp, n, p0, p1, c, ldc); break;
    case 2: packedGemmBf16Avx512(a, m, lda, packed, kp, n, p0, p1, c, ldc); break;
    default: packedGemmBf16Avx2(a, m, lda, packed, kp, n, p0, p1, c, ldc); break;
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

bool longAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (!fastPathsEnabled() || !detail::packedGemmAvailable()) return false;
  if (q.dim() != 4 || k.dim() != 4 || v.dim() != 4) return false;
  for (const auto* t : {&q, &k, &v})
    if (!t->device().is_cpu() || t->scalar_type() != torch::kFloat || t->stride(3) != 1) return false;
  const int64_t B = q.size(0), H = q.size(2), d = q.size(3), Lk = k.size(2);
  return (k.size(0) == B || k.size(0) == 1) && k.sizes() == v.sizes() && k.size(1) == H && k.size(3) == d &&
         Lk > 0 && d > 0 && q.size(1) > 0 && B > 0 && H > 0;
}

torch::Tensor longAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v, double scale,
                            torch::Tensor* probs) {
  TORCH_CHECK(longAttentionApplies(q, k, v), "longAttention: unsupported inputs q ", q.sizes(), " k ", k.sizes(),
              " v ", v.sizes());
  using detail::kPanel;
  const int64_t B = q.size(0), Lq = q.size(1), H = q.size(2), d = q.size(3), Lk = k.size(2), C = H * d;
  const int64_t Bk = k.size(0) == B ? B : 1;
  // Per (key batch, head): the keys as the weight of S = q·kᵀ ([Lk, d]: n = Lk, k = d) and the values as
  // the weight of O = P·v ([d, Lk] transposed), packed once for every query row that uses them.
  const int64_t kPanels = detail::packedPanels(Lk), vPanels = detail::packedPanels(d);
  const int64_t kPack = kPanels * d * kPanel, pack = kPack + vPanels * Lk * kPanel;
  auto packs = torch::empty({Bk * H * pack}, q.options());
  float* pk = packs.data_ptr<float>();
  const float *kp = k.data_ptr<float>(), *vp = v.data_ptr<float>(), *qp = q.data_ptr<float>();
  const int64_t ks0 = k.stride(0), ks1 = k.stride(1), ks2 = k.stride(2);
  const int64_t vs0 = v.stride(0), vs1 = v.stride(1), vs2 = v.stride(2);
  const int64_t qs0 = q.stride(0), qs1 = q.stride(1), qs2 = q.stride(2);
  at::parallel_for(0, Bk * H, std::max<int64_t>(1, detail::kElementwiseGrain / std::max<int64_t>(1, 2 * Lk * d)),
                   [&](int64_t t0, int64_t t1) {
                     for (int64_t t = t0; t < t1; ++t) {
                       const int64_t b = t / H, h = t % H;
                       detail::packWeight(kp + b * ks0 + h * ks1, ks2, Lk, d, pk + t * pack);
                       detail::packWeightT(vp + b * vs0 + h * vs1, vs2, d, Lk, pk + t * pack + kPack);
                     }
                   });
  auto out = torch::zeros({B, Lq, C}, q.options());
  float* op = out.data_ptr<float>();
  float* pp = nullptr;
  if (probs) {
    *probs = torch::empty({B, H, Lq, Lk}, q.options());
    pp = probs->data_ptr<float>();
  }
  // Tasks: (batch, head, block of kRows query rows), whose kRows x Lk scores stay in cache between the two
  // products and the softmax (32 rows of 4097 keys: 512 KiB). Below 256 k multiply-adds per chunk the
  // work stays on this thread.
  constexpr int64_t kRows = 32;
  const int64_t blocks = (Lq + kRows - 1) / kRows, tasks = B * H * blocks;
  const int64_t work = 2 * std::min(kRows, Lq) * Lk * d;
  const float sc = static_cast<float>(scale);
  at::parallel_for(0, tasks, std::max<int64_t>(1, 262144 / std::max<int64_t>(1, work)), [&](int64_t t0, int64_t t1) {
    std::vector<float> s(kRows * Lk), qs(kRows * d);
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t blk = t % blocks, h = (t / blocks) % H, b = t / (blocks * H);
      const int64_t r0 = blk * kRows, rows = std::min(kRows, Lq - r0);
      const float* packK = pk + ((Bk == 1 ? 0 : b) * H + h) * pack;
      for (int64_t r = 0; r < rows; ++r) {
        const float* qr = qp + b * qs0 + (r0 + r) * qs1 + h * qs2;
        for (int64_t e = 0; e < d; ++e) qs[r * d + e] = qr[e] * sc;
      }
      std::fill(s.begin(), s.begin() + rows * Lk, 0.f);
      detail::packedGemm(qs.data(), rows, d, packK, d, Lk, 0, kPanels, s.data(), Lk);
      detail::softmaxRows(s.data(), rows, Lk, Lk);
      if (pp) std::memcpy(pp + ((b * H + h) * Lq + r0) * Lk, s.data(), sizeof(float) * rows * Lk);
      detail::packedGemm(s.data(), rows, Lk, packK + kPack, Lk, d, 0, vPanels, op + (b * Lq + r0) * C + h * d, C);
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
