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

// Packed weights for the inference linears: W [n, k] (row stride ldw) as ceil(n / 32) panels of
// [k][32] floats (panel p holds output columns 32p..32p+31, zero beyond n). packedPanels() floats each.
constexpr int64_t kPanel = 32;
inline int64_t packedPanels(int64_t n) { return (n + kPanel - 1) / kPanel; }
void packWeight(const float* w, int64_t ldw, int64_t n, int64_t k, float* packed);

// Whether this CPU runs packedGemm (AVX2 with FMA, or AVX-512); 0 none, 1 AVX2, 2 AVX-512.
bool packedGemmAvailable();
int gemmIsaValue();

// C[:, 32p0 : min(n, 32p1)] += A · Wᵀ for panels [p0, p1) of the packed W: A [m, k] (row stride lda),
// C [m, n] (row stride ldc).
void packedGemm(const float* a, int64_t m, int64_t lda, const float* packed, int64_t k, int64_t n, int64_t p0,
                int64_t p1, float* c, int64_t ldc);

}  // namespace td::engine::model::ops::detail
