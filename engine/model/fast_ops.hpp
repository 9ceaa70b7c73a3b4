// Inference fast paths for the model's hot operations (linear layers, short attentions, GELU); they
// compute the same functions as LibTorch's operators, up to float rounding.
//
// linear: LibTorch hands a linear layer to OpenBLAS, which the engine holds at one thread (two thread
// pools fighting over the cores are far slower, see engine/core/blas_threads.hpp), so every matrix
// product would run on one core, with OpenBLAS's AVX2 kernels. When no gradient is recorded (planning,
// evaluation, the studio) linear() instead splits the output columns over LibTorch's intra-op threads
// and each thread runs a single-threaded sgemm into its columns of the output: oneDNN's sgemm where
// it is loaded (Debian's LibTorch links the system oneDNN, which also runs LibTorch's convolutions and
// picks its kernels from the CPU's features), OpenBLAS's otherwise. Training (grad mode on) and other
// devices take LibTorch's own path. Products of few rows (every linear of the denoising loop) go to
// the engine's own packed GEMM instead (LinearBackend::Packed). TD_LINEAR=plain (LibTorch's operators
// everywhere, the fused kernels included), TD_LINEAR=split (the OpenBLAS split even where oneDNN is
// loaded) or TD_LINEAR=dnnl (oneDNN without the packed GEMM) picks a path by hand.
//
// geluTanh: GELU with the tanh approximation (the DiT's MLP). LibTorch 1.13's CPU kernel for it is
// scalar; 0.5·(1 + tanh(u)) = sigmoid(2u) gives the same function from vectorised kernels.
#pragma once
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/types.h>

namespace td::engine::model::ops {

// y = x·wᵀ + b over the last dimension of x (as torch::nn::functional::linear); b may be undefined.
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);

// The same for a torch::nn::Linear module (its weight and bias).
inline torch::Tensor linear(const torch::nn::Linear& l, const torch::Tensor& x) {
  return linear(x, l->weight, l->bias);
}

// geluTanh(linear(x, w, b)), the GELU applied by each thread to its columns as they come out of the
// product (the DiT's first MLP layer).
torch::Tensor linearGelu(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);

// z + gate.unsqueeze(1) · linear(x, w, b): an adaLN-Zero gated residual fused into the product.
// x [B, L, k], z [B, L, n], gate [B or 1, n].
torch::Tensor linearGatedAdd(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                             const torch::Tensor& z, const torch::Tensor& gate);

// z + gate.unsqueeze(1) · y in one pass: z, y [B, L, C], gate [B or 1, C].
torch::Tensor gatedAdd(const torch::Tensor& z, const torch::Tensor& gate, const torch::Tensor& y);

// DiT's modulate(LayerNorm(x), shift, scale) = LN(x) · (1 + scale) + shift in one pass over each row;
// LayerNorm without affine parameters, over the last dimension. x [B, L, C], shift/scale [B or 1, C].
torch::Tensor normModulate(const torch::Tensor& x, const torch::Tensor& shift, const torch::Tensor& scale,
                           double eps);

// Whether the fast paths apply on this thread: no gradient recorded, no PlainLinearScope, and not
// TD_LINEAR=plain. Each op also checks its inputs (CPU, float) and otherwise composes LibTorch's ops.
bool fastPathsEnabled();

// Plain: LibTorch's linear. Split: columns over threads, OpenBLAS in each. Dnnl: the same with oneDNN.
// Packed: the engine's own GEMM (AVX-512 or AVX2) on weights packed once into 32-column panels, split by
// panels over threads, for products of up to kPackedMaxRows rows (larger ones take Dnnl or Split).
enum class LinearBackend { Plain, Split, Dnnl, Packed };
constexpr int64_t kPackedMaxRows = 512;

// Packed weights held for inference (each packed the first time a fast linear uses it, repacked when the
// tensor is written to, dropped once it is freed): how many, and their floats.
struct PackedCacheStats {
  int64_t entries = 0, floats = 0, bf16Values = 0;  // floats of float packings, values of bf16 ones
};
PackedCacheStats packedCacheStats();

// The packed GEMM's kernel on this CPU: "avx512", "avx2" (also with TD_GEMM_ISA=avx2) or "none".
const char* packedGemmIsa();

// The precision of the products the packed GEMM runs on this thread. Fp32 (the default): float weights
// and inputs. Bf16: weights and inputs rounded to bfloat16 (8 significant bits), products exact and
// summed in float, as a GPU's bf16 matrix units do; 2x the float kernel's arithmetic rate on a CPU with
// AVX512_BF16 (VDPBF16PS), emulated with the same results elsewhere (bf16GemmKernel()). Products the
// packed GEMM does not serve (more than kPackedMaxRows rows, no AVX2) stay float. TrajDiff::encode also
// reads it (a bf16 copy of the backbone). Opt-in: the planner sets it for a plan when asked
// (PlanRequest::precision).
enum class MatmulPrecision { Fp32, Bf16 };
MatmulPrecision matmulPrecision();
class MatmulPrecisionScope {
 public:
  explicit MatmulPrecisionScope(MatmulPrecision p);
  ~MatmulPrecisionScope();
  MatmulPrecisionScope(const MatmulPrecisionScope&) = delete;
  MatmulPrecisionScope& operator=(const MatmulPrecisionScope&) = delete;

 private:
  MatmulPrecision previous_;
};
// The bf16 kernel on this CPU: "avx512_bf16" (native), "avx512-emulated", "avx2-emulated" or "none".
const char* bf16GemmKernel();

// The backend inference linears use in this process (from TD_LINEAR and what is loaded).
LinearBackend linearBackend();

// Whether oneDNN's sgemm was found in the process.
bool dnnlSgemmAvailable();

// True when linear() would split this product ([m, k] x [k, n]) over threads.
bool splitsLinear(int64_t m, int64_t n, int64_t k);

// While alive, linear() on this thread takes LibTorch's own path (the benchmarks count FLOPs with the
// LibTorch profiler, which sees ATen operators only).
class PlainLinearScope {
 public:
  PlainLinearScope();
  ~PlainLinearScope();
  PlainLinearScope(const PlainLinearScope&) = delete;
  PlainLinearScope& operator=(const PlainLinearScope&) = delete;

 private:
  bool previous_;
};

// softmax(q·kᵀ·scale)·v for short key sets, in one pass over each head, without the transposes,
// copies and tiny batched products of the general path (the DiT's 8-token self-attention, its
// cross-attention onto the cached Q_BEV keys, shared by the K samples, the Q-former's self-attention).
// q [B, Lq, H, d]; k, v [Bk, H, Lk, d] with Bk = B or 1 (shared by the batch: each head's keys are
// transposed once); any strides with a contiguous last dimension. Returns
// [B, Lq, H·d]; when probs is given, also the attention weights [B, H, Lq, Lk] into *probs.
torch::Tensor smallAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                             double scale, torch::Tensor* probs = nullptr);

// Whether smallAttention() serves these tensors (fastPathsEnabled(), CPU, float, Lk·d ≤ 4096).
bool smallAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// The same function for any key count (the TrajBEV queries onto the 4097 BEV tokens, the Q-former, the
// GPT fusion's self-attention): per (key batch, head) the keys and values packed once for the packed
// GEMM; per block of 32 query rows S = q·kᵀ·scale, a softmax in place while S is in cache, O = S·v; the
// blocks split over LibTorch's threads. Same operands, result and probs as smallAttention. (LibTorch's
// path runs these as batched products on OpenBLAS's single thread, with the other core idle.)
torch::Tensor longAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v, double scale,
                            torch::Tensor* probs = nullptr);

// Whether longAttention() serves these tensors (fastPathsEnabled(), the packed GEMM, CPU, float).
bool longAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// max_pool2d(x, k, stride s, padding p) (the ResNet stems' 3x3 / 2 pooling): LibTorch 1.13's CPU kernel
// also computes the indices, which inference never reads (and is scalar in bf16). x [B, C, H, W], float
// or bf16; the same values, NaN included.
torch::Tensor maxPool2d(const torch::Tensor& x, int64_t k, int64_t s, int64_t p);

// ln(x). A bf16 x (the bf16 backbone's GPT fusion and BEV norm) is normalised in float and rounded back
// once: LibTorch 1.13's bf16 CPU layer norm is slow (the paper encode's norms: 17.9 ms in bf16, 4.1 ms so,
// conversions included).
torch::Tensor layerNorm(torch::nn::LayerNorm& ln, const torch::Tensor& x);

// GELU, tanh approximation (torch.nn.functional.gelu(x, approximate="tanh")).
torch::Tensor geluTanh(const torch::Tensor& x);

}  // namespace td::engine::model::ops
