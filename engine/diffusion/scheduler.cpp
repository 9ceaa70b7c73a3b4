// Noise schedules and the DDPM / DDIM update rules (Eqs. 3, 5; Song et al. 2021 for DDIM).
#include "engine/diffusion/scheduler.hpp"

#include <cmath>

#include "engine/core/error.hpp"

namespace td::engine::diffusion {

NoiseScheduler::NoiseScheduler(const model::DiffusionConfig& cfg) {
  const int T = cfg.trainSteps;
  if (T < 2) throw Error("diffusion: train_steps must be >= 2");
  m_betas.resize(T);
  if (cfg.schedule == "linear") {
    for (int i = 0; i < T; ++i) m_betas[i] = cfg.betaStart + (cfg.betaEnd - cfg.betaStart) * i / (T - 1);
  } else if (cfg.schedule == "scaled_linear") {
    const double a = std::sqrt(cfg.betaStart), b = std::sqrt(cfg.betaEnd);
    for (int i = 0; i < T; ++i) {
      const double s = a + (b - a) * i / (T - 1);
      m_betas[i] = s * s;
    }
  } else if (cfg.schedule == "cosine") {
    // ᾱ(t) = cos²((t/T + s)/(1 + s) · π/2), β_t = 1 - ᾱ(t+1)/ᾱ(t), clipped at 0.999.
    auto f = [&](double t) {
      const double s = 0.008;
      const double c = std::cos((t / T + s) / (1 + s) * 3.14159265358979323846 / 2);
      return c * c;
    };
    for (int i = 0; i < T; ++i) m_betas[i] = std::min(1.0 - f(i + 1) / f(i), 0.999);
  } else {
    throw Error("diffusion: unknown schedule '" + cfg.schedule + "'");
  }
  m_alphaBar.resize(T);
  double p = 1.0;
  for (int i = 0; i < T; ++i) m_alphaBar[i] = (p *= 1.0 - m_betas[i]);
  std::vector<float> sa(T), s1(T);
  for (int i = 0; i < T; ++i) {
    sa[i] = static_cast<float>(std::sqrt(m_alphaBar[i]));
    s1[i] = static_cast<float>(std::sqrt(1.0 - m_alphaBar[i]));
  }
  m_sqrtAb = torch::tensor(sa);
  m_sqrt1mAb = torch::tensor(s1);
}

torch::Tensor NoiseScheduler::qSample(const torch::Tensor& x0, const torch::Tensor& noise,
                                      const torch::Tensor& t) const {
  TORCH_CHECK(t.dim() == 1 && t.size(0) == x0.size(0), "qSample: t must be [B]");
  std::vector<int64_t> shape(x0.dim(), 1);
  shape[0] = x0.size(0);
  auto idx = t.to(torch::kCPU, torch::kLong);
  auto a = m_sqrtAb.index_select(0, idx).view(shape).to(x0.device());
  auto b = m_sqrt1mAb.index_select(0, idx).view(shape).to(x0.device());
  return a * x0 + b * noise;
}

std::vector<int> NoiseScheduler::ddimTimesteps(int steps) const {
  const int T = trainSteps();
  if (steps < 1 || steps > T) throw Error("diffusion: sample steps must be in [1, " + std::to_string(T) + "]");
  const int ratio = T / steps;
  std::vector<int> ts(steps);
  for (int i = 0; i < steps; ++i) ts[i] = (steps - 1 - i) * ratio;
  return ts;
}

DdimCoefficients NoiseScheduler::ddimCoefficients(int t, int prev, double eta) const {
  DdimCoefficients c;
  c.t = t;
  c.prev = prev;
  c.alphaBar = m_alphaBar.at(t);
  c.alphaBarPrev = prev >= 0 ? m_alphaBar.at(prev) : 1.0;
  const double var = (1 - c.alphaBarPrev) / (1 - c.alphaBar) * (1 - c.alphaBar / c.alphaBarPrev);
  c.sigma = eta * std::sqrt(std::max(var, 0.0));
  c.dirCoef = std::sqrt(std::max(1 - c.alphaBarPrev - c.sigma * c.sigma, 0.0));
  return c;
}

torch::Tensor NoiseScheduler::predictX0(const torch::Tensor& xt, const torch::Tensor& eps, int t) const {
  const double ab = m_alphaBar.at(t);
  return (xt - std::sqrt(1 - ab) * eps) / std::sqrt(ab);
}

torch::Tensor NoiseScheduler::ddimStep(const torch::Tensor& x0, const torch::Tensor& eps,
                                       const DdimCoefficients& c, const torch::Tensor& noise) const {
  auto out = std::sqrt(c.alphaBarPrev) * x0 + c.dirCoef * eps;
  if (c.sigma > 0) out = out + c.sigma * noise;
  return out;
}

double NoiseScheduler::posteriorVariance(int t) const {
  if (t <= 0) return 0.0;
  return (1 - m_alphaBar[t - 1]) / (1 - m_alphaBar[t]) * m_betas[t];
}

torch::Tensor NoiseScheduler::ddpmStep(const torch::Tensor& xt, const torch::Tensor& eps, int t,
                                       const torch::Tensor& noise) const {
  const double alpha = 1 - m_betas.at(t);
  auto mean = (xt - (1 - alpha) / std::sqrt(1 - m_alphaBar[t]) * eps) / std::sqrt(alpha);
  if (t == 0) return mean;
  return mean + std::sqrt(posteriorVariance(t)) * noise;
}

}  // namespace td::engine::diffusion
