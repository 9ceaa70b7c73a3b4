// DDPM forward process (Eq. 3) and the DDIM / DDPM-ancestral (Eq. 5) update rules: plain math on
// tensors, no model inside. Schedules: linear, scaled_linear (diffusers), cosine (Nichol & Dhariwal).
#pragma once
#include <torch/torch.h>

#include <vector>

#include "engine/model/config.hpp"

namespace td::engine::diffusion {

struct DdimCoefficients {
  int t = 0, prev = -1;
  double alphaBar = 1.0, alphaBarPrev = 1.0;  // ᾱ_t and ᾱ_prev (ᾱ_{-1} = 1, set_alpha_to_one)
  double sigma = 0.0;                         // η · sqrt((1-ᾱ_prev)/(1-ᾱ_t)) · sqrt(1 - ᾱ_t/ᾱ_prev)
  double dirCoef = 0.0;                       // sqrt(1 - ᾱ_prev - σ²)
};

class NoiseScheduler {
 public:
  explicit NoiseScheduler(const model::DiffusionConfig& cfg);

  int trainSteps() const { return static_cast<int>(m_betas.size()); }
  const std::vector<double>& betas() const { return m_betas; }
  const std::vector<double>& alphasCumprod() const { return m_alphaBar; }

  // Eq. 3 reparameterised: x_t = sqrt(ᾱ_t) x_0 + sqrt(1 - ᾱ_t) ε; t [B] int64, x0/noise [B, ...].
  torch::Tensor qSample(const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& t) const;

  // DDIM timesteps, "leading" spacing as diffusers: t_i = i · (T / S), descending; 1000/20 -> 950 … 0.
  std::vector<int> ddimTimesteps(int steps) const;
  DdimCoefficients ddimCoefficients(int t, int prev, double eta) const;

  // x0 from ε: (x_t - sqrt(1-ᾱ_t) ε) / sqrt(ᾱ_t).
  torch::Tensor predictX0(const torch::Tensor& xt, const torch::Tensor& eps, int t) const;
  // One DDIM step from t to prev. `noise` is used only when σ > 0. `x0` may be clipped by the caller.
  torch::Tensor ddimStep(const torch::Tensor& x0, const torch::Tensor& eps, const DdimCoefficients& c,
                         const torch::Tensor& noise) const;
  // Eq. 5: x_{t-1} = (x_t - (1-α_t)/sqrt(1-ᾱ_t) ε) / sqrt(α_t) + σ_t δ, σ_t² = β̃_t.
  torch::Tensor ddpmStep(const torch::Tensor& xt, const torch::Tensor& eps, int t,
                         const torch::Tensor& noise) const;
  double posteriorVariance(int t) const;  // β̃_t = (1-ᾱ_{t-1})/(1-ᾱ_t) β_t

 private:
  std::vector<double> m_betas, m_alphaBar;
  torch::Tensor m_sqrtAb, m_sqrt1mAb;  // float32 lookup tables for qSample
};

}  // namespace td::engine::diffusion
