// Eq. 11: velocity-aware Gaussian heatmap target.
#include "engine/train/heatmap_target.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"

namespace td::engine::train {

bool BevGrid::cellOf(double x, double y, int& i, int& j) const {
  const double fi = std::floor((x + range) / cell()), fj = std::floor((y + range) / cell());
  if (!(fi >= 0 && fi < size && fj >= 0 && fj < size)) return false;
  i = static_cast<int>(fi);
  j = static_cast<int>(fj);
  return true;
}

std::vector<float> gaussianHeatmap(const std::vector<float>& poses, const std::vector<float>& speeds,
                                   const BevGrid& g, const model::TargetConfig& cfg) {
  if (poses.size() % 3 != 0 || poses.size() / 3 != speeds.size())
    throw Error("heatmap target: poses must be T×3 and speeds T (got " + std::to_string(poses.size()) +
                " and " + std::to_string(speeds.size()) + ")");
  std::vector<float> hm(size_t(g.size) * g.size, 0.0f);
  const double c = g.cell();
  for (size_t k = 0; k < speeds.size(); ++k) {
    int ci, cj;
    if (!g.cellOf(poses[3 * k], poses[3 * k + 1], ci, cj)) continue;
    const double sigma = cfg.constantSigma > 0 ? cfg.constantSigma
                                               : std::max(cfg.gamma * std::fabs(speeds[k]), cfg.sigmaMin);
    const double cx = g.centreX(ci), cy = g.centreY(cj);
    const int r = static_cast<int>(std::ceil(3.5 * sigma / c));  // exp(-6.1) < 0.0022 beyond
    for (int i = std::max(0, ci - r); i <= std::min(g.size - 1, ci + r); ++i) {
      const double dx = g.centreX(i) - cx;
      for (int j = std::max(0, cj - r); j <= std::min(g.size - 1, cj + r); ++j) {
        const double dy = g.centreY(j) - cy;
        const float v = static_cast<float>(std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma)));
        float& dst = hm[size_t(i) * g.size + j];
        dst = std::max(dst, v);
      }
    }
  }
  return hm;
}

std::vector<float> speedsFromPoses(const std::vector<float>& poses, double dt) {
  std::vector<float> v(poses.size() / 3);
  double px = 0, py = 0;
  for (size_t k = 0; k < v.size(); ++k) {
    const double x = poses[3 * k], y = poses[3 * k + 1];
    v[k] = static_cast<float>(std::hypot(x - px, y - py) / dt);
    px = x, py = y;
  }
  return v;
}

}  // namespace td::engine::train
