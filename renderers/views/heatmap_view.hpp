// Heatmap view: predicted BEV heatmap (sigmoid) and the Gaussian target side by side on one shared
// colour scale with a colour bar, their difference on a diverging map, and the focal loss value.
#pragma once
#include <string>
#include <vector>

#include "renderers/views/view_common.hpp"

namespace td::render {

// Paper Eq. 12 (CornerNet's Gaussian focal loss, α = 2, γ = 4) on probabilities p =
// sigmoid(logits): -1/N Σ [ (1-p)^α log p            where y = 1
//          (1-y)^γ p^α log(1-p)     otherwise ],  N = number of cells with y = 1 (at least 1),
// p clamped to [1e-4, 1 - 1e-4] as engine/train/losses.hpp does.
double gaussianFocalLoss(const std::vector<float>& prob, const std::vector<float>& target,
                         double alpha = 2.0, double gamma = 4.0);

struct HeatmapView {
  int size = 0;                  // N: both grids are N x N, [x-cell][y-cell] (BevGrid convention)
  std::vector<float> predicted;  // sigmoid probabilities
  std::vector<float> target;     // Gaussian target; empty: only the prediction is drawn
  double focalLoss = -1;         // < 0: not shown
  std::string title;
};

// The shared scale [min, max] over the prediction and the target (what the colour bar shows).
void heatmapRange(const HeatmapView& v, double& vmin, double& vmax);

// Draws one N x N grid into `r` (square, centred): cell (i, j) at row N-1-i, column N-1-j, so x
// (forward) points up and y (left) points left, as in the BEV view.
void drawGrid(ImDrawList& dl, const Rect& r, int n, const std::vector<float>& values, Colormap map,
              double vmin, double vmax, unsigned alpha = 255);
Rect squareIn(const Rect& r);

void drawHeatmap(ImDrawList& dl, const Rect& r, const HeatmapView& view, const Style& style);

}  // namespace td::render
