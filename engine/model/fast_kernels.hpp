// Raw float kernels behind fast_ops (internal to engine/model): each is compiled for AVX-512, AVX2 and
// the baseline, picked at load time by the CPU's features (GCC target_clones).
#pragma once
#include <cstdint>

namespace td::engine::model::ops::detail {

// Elementwise kernels run on one thread below this many elements (the fork/join would cost more).
constexpr int64_t kElementwiseGrain = 32 * 1024;

// y[r, c] = GELU_tanh(y[r, c]) for rows [0, rows), columns [c0, c1); row stride ld.
void geluColumns(float* y, int64_t ld, int64_t rows, int64_t c0, int64_t c1);

// out[r, c] = z[r, c] + g[r / L, c] · y[r, c] (gate row stride gs0, 0 when one gate row serves all),
// rows [r0, r1), columns [c0, c1); all matrices with row stride ld. out may alias y or z.
void gatedAddColumns(float* out, const float* y, const float* z, int64_t ld, const float* g, int64_t gs0,
                     int64_t L, int64_t r0, int64_t r1, int64_t c0, int64_t c1);

// y[r, :] = LayerNorm(x[r, :]) · (1 + scale[r / L, :]) + shift[r / L, :], no affine, over C columns
// (modulation row stride ms0, 0 when one row serves all); rows [r0, r1).
void normModulateRows(const float* x, float* y, int64_t C, int64_t L, const float* shift, const float* scale,
                      int64_t ms0, float eps, int64_t r0, int64_t r1);

// y[q, i] = act(x[q, i] · a[c] + b[c] + r), c = q % C, for planes q in [q0, q1) of HW elements each, where
// r = res[q, i] · ra[c] + rb[c] (ra null: res[q, i]; res null: 0) and act is max(0, ·) when relu (NaN
// stays NaN). y may alias x or res. A batch norm at inference, its residual and ReLU in one pass.
void affineActPlanes(const float* x, float* y, int64_t HW, int64_t C, const float* a, const float* b,
                     const float* res, const float* ra, const float* rb, bool relu, int64_t q0, int64_t q1);

// Max pooling (kernel k, stride s, zero-free padding p, as torch's max_pool2d: padded cells are ignored,
// NaN wins) of planes [q0, q1) of x [·, H, W] into y [·, OH, OW].
void maxPoolPlanes(const float* x, float* y, int64_t H, int64_t W, int64_t OH, int64_t OW, int64_t k, int64_t s,
                   int64_t p, int64_t q0, int64_t q1);
// The same on bfloat16 planes (the bf16 backbone's stems).
void maxPoolPlanesBf16(const uint16_t* x, uint16_t* y, int64_t H, int64_t W, int64_t OH, int64_t OW, int64_t k,
                       int64_t s, int64_t p, int64_t q0, int64_t q1);

// Packed weights for the inference linears: W [n, k] (row stride ldw) as ceil(n / 32) panels of
// [k][32] floats (panel p holds output columns 32p..32p+31, zero beyond n). packedPanels() floats each.
constexpr int64_t kPanel = 32;
inline int64_t packedPanels(int64_t n) { return (n + kPanel - 1) / kPanel; }
void packWeight(const float* w, int64_t ldw, int64_t n, int64_t k, float* packed);

// The same packing for W given transposed: element (column j, e) at wt[e · ldt + j] (the values of an
// attention head, [Lk, d], as the weight of the product P · V).
void packWeightT(const float* wt, int64_t ldt, int64_t n, int64_t k, float* packed);

// s[r, :] = softmax(s[r, :]) over n columns for rows [0, rows), row stride ld (max-subtracted, e^x as the
// attention kernels compute it).
void softmaxRows(float* s, int64_t rows, int64_t n, int64_t ld);

// Whether this CPU runs packedGemm (AVX2 with FMA, or AVX-512); 0 none, 1 AVX2, 2 AVX-512.
bool packedGemmAvailable();
int gemmIsaValue();

// C[:, 32p0 : min(n, 32p1)] += A · Wᵀ for panels [p0, p1) of the packed W: A [m, k] (row stride lda),
// C [m, n] (row stride ldc). isa: a gemmIsaValue() kernel no better than this CPU's, -1 the best.
void packedGemm(const float* a, int64_t m, int64_t lda, const float* packed, int64_t k, int64_t n, int64_t p0,
                int64_t p1, float* c, int64_t ldc, int isa = -1);

// ---- bfloat16 products (opt-in: ops::MatmulPrecisionScope) ----
// float -> bfloat16 bits as VCVTNEPS2BF16 converts (nearest, ties to even; denormals to a signed zero;
// NaN stays NaN), and back (exact).
uint16_t bf16Bits(float x);
float bf16Float(uint16_t h);
// A row of k values takes bf16Pairs(k) pairs (2 bf16 each, the odd one in the high half).
inline int64_t bf16Pairs(int64_t k) { return (k + 1) / 2; }
// W [n, k] (row stride ldw) as packedPanels(n) panels of [bf16Pairs(k)][32 columns][2] bf16, zero beyond
// n and k: packedPanels(n) · bf16Pairs(k) · 64 values.
void packWeightBf16(const float* w, int64_t ldw, int64_t n, int64_t k, uint16_t* packed);
// Rows [0, m) of a (row stride lda, k columns) as bf16 into out (row stride ldo ≥ k, even; zero-padded).
void toBf16Rows(const float* a, int64_t m, int64_t lda, int64_t k, uint16_t* out, int64_t ldo);
// The bf16 GEMM's kernel: 3 VDPBF16PS (AVX512_BF16), 2 emulated on AVX-512F, 1 emulated on AVX2, 0 none.
// TD_GEMM_ISA=avx512 keeps the emulated AVX-512 kernel on an AVX512_BF16 CPU; =avx2 the AVX2 one.
int bf16IsaValue();
// C[:, 32p0 : min(n, 32p1)] += A · Wᵀ with A as bf16 rows (row stride lda, even) and W from
// packWeightBf16 with kp = bf16Pairs(k) pairs; products exact, accumulated in float (each lane
// c += a_odd·w_odd, then += a_even·w_even, VDPBF16PS's order). Every kernel gives the same bits. isa: a
// bf16IsaValue() kernel no better than this CPU's, -1 the best.
void packedGemmBf16(const uint16_t* a, int64_t m, int64_t lda, const uint16_t* packed, int64_t kp, int64_t n,
                    int64_t p0, int64_t p1, float* c, int64_t ldc, int isa = -1);

}  // namespace td::engine::model::ops::detail
