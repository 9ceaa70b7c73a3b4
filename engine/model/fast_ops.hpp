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
// devices take LibTorch's own path. TD_LINEAR=plain (LibTorch's operators everywhere, smallAttention
// included) or TD_LINEAR=split (the OpenBLAS split even where oneDNN is loaded) picks a path by hand.
//
// geluTanh: GELU with the tanh approximation (the DiT's MLP). LibTorch 1.13's CPU kernel for it is
// scalar; 0.5·(1 + tanh(u)) = sigmoid(2u) gives the same function from vectorised kernels.
#pragma once
#include <torch/nn/modules/linear.h>
#include <torch/types.h>

namespace td::engine::model::ops {

// y = x·wᵀ + b over the last dimension of x (as torch::nn::functional::linear); b may be undefined.
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);

// The same for a torch::nn::Linear module (its weight and bias).
inline torch::Tensor linear(const torch::nn::Linear& l, const torch::Tensor& x) {
  return linear(x, l->weight, l->bias);
}

// Plain: LibTorch's linear. Split: columns over threads, OpenBLAS in each. Dnnl: the same with oneDNN.
enum class LinearBackend { Plain, Split, Dnnl };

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

// softmax(q·kᵀ·scale)·v for short key sets, in one pass over each (batch, head), without the
// transposes, copies and tiny batched products of the general path (the DiT's 8-token self-attention,
// and its cross-attention onto the 64 cached Q_BEV keys for one sample). q [B, Lq, H, d]; k, v [Bk, H, Lk, d] with
// Bk = B or 1 (shared by the batch); any strides with a contiguous last dimension. Returns
// [B, Lq, H·d]; when probs is given, also the attention weights [B, H, Lq, Lk] into *probs.
torch::Tensor smallAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                             double scale, torch::Tensor* probs = nullptr);

// Whether smallAttention() serves these tensors (inference, CPU, float, Lk·d ≤ 4096, not TD_LINEAR=plain).
bool smallAttentionApplies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// GELU, tanh approximation (torch.nn.functional.gelu(x, approximate="tanh")).
torch::Tensor geluTanh(const torch::Tensor& x);

}  // namespace td::engine::model::ops
