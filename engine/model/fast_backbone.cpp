// The scene encoder's CNN-side fast paths: batch norm + residual + ReLU in one pass, max pooling (float
// and bf16), and the bf16 backbone's layer norms computed in float. The kernels are compiled for
// AVX-512, AVX2 + FMA and the baseline like those in fast_kernels.cpp; see fast_kernels.hpp and
// fast_ops.hpp for their contracts.
#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>
#include <torch/nn/functional/pooling.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "engine/model/fast_kernels.hpp"
#include "engine/model/fast_ops.hpp"

#define TD_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define TD_INLINE inline __attribute__((always_inline))

namespace td::engine::model::ops {

namespace {
// The float a bfloat16 value stands for (its high half).
TD_INLINE float bf16Value(uint16_t h) {
  const uint32_t b = uint32_t(h) << 16;
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}
}  // namespace

namespace detail {

TD_CLONES void affineActPlanes(const float* x, float* y, int64_t HW, int64_t C, const float* a, const float* b,
                               const float* res, const float* ra, const float* rb, bool relu, int64_t q0, int64_t q1) {
  for (int64_t q = q0; q < q1; ++q) {
    const int64_t c = q % C;
    const float ac = a[c], bc = b[c] + (res && ra ? rb[c] : 0.f), rc = ra ? ra[c] : 1.f;
    const float* xq = x + q * HW;
    const float* rq = res ? res + q * HW : nullptr;
    float* yq = y + q * HW;
    if (rq && relu) {
#pragma omp simd
      for (int64_t i = 0; i < HW; ++i) {
        const float v = xq[i] * ac + rq[i] * rc + bc;
        yq[i] = v < 0.f ? 0.f : v;
      }
    } else if (rq) {
#pragma omp simd
      for (int64_t i = 0; i < HW; ++i) yq[i] = xq[i] * ac + rq[i] * rc + bc;
    } else if (relu) {
#pragma omp simd
      for (int64_t i = 0; i < HW; ++i) {
        const float v = xq[i] * ac + bc;
        yq[i] = v < 0.f ? 0.f : v;
      }
    } else {
#pragma omp simd
      for (int64_t i = 0; i < HW; ++i) yq[i] = xq[i] * ac + bc;
    }
  }
}

// Max pooling over one element type; E converts an element to the float it stands for (the maximum is
// an element of the window, so bf16 stays exact).
template <typename T, typename E>
TD_INLINE void maxPoolPlanesT(const T* x, T* y, int64_t H, int64_t W, int64_t OH, int64_t OW, int64_t k, int64_t s,
                              int64_t p, int64_t q0, int64_t q1, E val) {
  std::vector<T> col(W);
  for (int64_t q = q0; q < q1; ++q) {
    const T* xq = x + q * H * W;
    T* yq = y + q * OH * OW;
    for (int64_t oy = 0; oy < OH; ++oy) {
      // The window's rows, reduced column by column (contiguous), then the columns' windows.
      const int64_t iy0 = std::max<int64_t>(0, oy * s - p), iy1 = std::min<int64_t>(H, oy * s - p + k);
      std::memcpy(col.data(), xq + iy0 * W, sizeof(T) * W);
      for (int64_t iy = iy0 + 1; iy < iy1; ++iy) {
        const T* row = xq + iy * W;
        T* cm = col.data();
#pragma omp simd
        for (int64_t i = 0; i < W; ++i) {
          const float r = val(row[i]), c = val(cm[i]);
          cm[i] = (r > c || r != r) ? row[i] : cm[i];
        }
      }
      T* yr = yq + oy * OW;
      for (int64_t ox = 0; ox < OW; ++ox) {
        const int64_t ix0 = std::max<int64_t>(0, ox * s - p), ix1 = std::min<int64_t>(W, ox * s - p + k);
        T m = col[ix0];
        for (int64_t ix = ix0 + 1; ix < ix1; ++ix) {
          const float c = val(col[ix]), mv = val(m);
          m = (c > mv || c != c) ? col[ix] : m;
        }
        yr[ox] = m;
      }
    }
  }
}

TD_CLONES void maxPoolPlanes(const float* x, float* y, int64_t H, int64_t W, int64_t OH, int64_t OW, int64_t k,
                             int64_t s, int64_t p, int64_t q0, int64_t q1) {
  maxPoolPlanesT(x, y, H, W, OH, OW, k, s, p, q0, q1, [](float v) { return v; });
}

TD_CLONES void maxPoolPlanesBf16(const uint16_t* x, uint16_t* y, int64_t H, int64_t W, int64_t OH, int64_t OW,
                                 int64_t k, int64_t s, int64_t p, int64_t q0, int64_t q1) {
  maxPoolPlanesT(x, y, H, W, OH, OW, k, s, p, q0, q1, [](uint16_t h) { return bf16Value(h); });
}

}  // namespace detail

torch::Tensor maxPool2d(const torch::Tensor& x, int64_t k, int64_t s, int64_t p) {
  namespace F = torch::nn::functional;
  const bool bf16 = x.scalar_type() == torch::kBFloat16;
  if (!fastPathsEnabled() || x.dim() != 4 || !x.device().is_cpu() || !(bf16 || x.scalar_type() == torch::kFloat) ||
      !x.is_contiguous() || k < 1 || s < 1 || p < 0 || 2 * p > k)
    return F::max_pool2d(x, F::MaxPool2dFuncOptions(k).stride(s).padding(p));
  const int64_t H = x.size(2), W = x.size(3), OH = (H + 2 * p - k) / s + 1, OW = (W + 2 * p - k) / s + 1;
  TORCH_CHECK(H + 2 * p >= k && W + 2 * p >= k, "maxPool2d: input ", x.sizes(), " smaller than the kernel ", k);
  auto y = torch::empty({x.size(0), x.size(1), OH, OW}, x.options());
  const int64_t planes = x.size(0) * x.size(1);
  at::parallel_for(0, planes, std::max<int64_t>(1, detail::kElementwiseGrain / std::max<int64_t>(1, H * W)),
                   [&](int64_t q0, int64_t q1) {
                     if (bf16)
                       detail::maxPoolPlanesBf16(static_cast<const uint16_t*>(x.data_ptr()),
                                                 static_cast<uint16_t*>(y.data_ptr()), H, W, OH, OW, k, s, p, q0, q1);
                     else
                       detail::maxPoolPlanes(x.data_ptr<float>(), y.data_ptr<float>(), H, W, OH, OW, k, s, p, q0, q1);
                   });
  return y;
}

torch::Tensor layerNorm(torch::nn::LayerNorm& ln, const torch::Tensor& x) {
  if (x.scalar_type() != torch::kBFloat16 || !x.device().is_cpu() || c10::GradMode::is_enabled())
    return ln->forward(x);
  const auto& o = ln->options;
  auto w = ln->weight.defined() ? ln->weight.to(torch::kFloat) : torch::Tensor();
  auto b = ln->bias.defined() ? ln->bias.to(torch::kFloat) : torch::Tensor();
  return torch::layer_norm(x.to(torch::kFloat), o.normalized_shape(), w, b, o.eps()).to(torch::kBFloat16);
}

}  // namespace td::engine::model::ops
