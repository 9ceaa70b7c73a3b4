// Gaussian BEV heatmap target (paper Eq. 11) on the F_bev grid. Torch-free.
//
// Grid convention (same as the LiDAR histogram and F_bev): row i covers x (forward) and column j
// covers y (left); cell (i, j) has its centre at (-R + (i + 0.5) c, -R + (j + 0.5) c) with c = 2R / N.
// The ego rear axle (0, 0) is the corner shared by cells N/2-1 and N/2 in both axes.
#pragma once
#include <vector>

#include "engine/model/config.hpp"

namespace td::engine::train {

struct BevGrid {
  int size = 64;        // N cells per side
  double range = 32.0;  // R: the grid covers [-R, R] metres in x and y
  double cell() const { return 2.0 * range / size; }
  // Cell containing (x, y); false when outside the grid.
  bool cellOf(double x, double y, int& i, int& j) const;
  double centreX(int i) const { return -range + (i + 0.5) * cell(); }
  double centreY(int j) const { return -range + (j + 0.5) * cell(); }
};

// poses: T waypoints × (x, y, heading) in the ego frame; speeds: |v| at each waypoint (m/s).
// GT(x,y) = max_i exp(-|p - c_i|² / (2 σ_i²)) with c_i the centre of waypoint i's cell (so the peak is
// exactly 1 there, as CenterNet draws it) and σ_i = max(Γ v_i, σ_min), or σ = constant_sigma when set.
std::vector<float> gaussianHeatmap(const std::vector<float>& poses, const std::vector<float>& speeds,
                                   const BevGrid& grid, const model::TargetConfig& cfg);

// Speeds at each of the T future poses from the poses themselves (0.5 s apart, starting at the ego):
// v_i = |p_i - p_{i-1}| / dt with p_0 = origin. For when the data gives no speeds.
std::vector<float> speedsFromPoses(const std::vector<float>& poses, double dt = 0.5);

}  // namespace td::engine::train
