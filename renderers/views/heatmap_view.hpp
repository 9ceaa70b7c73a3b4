// Heatmap view: predicted BEV heatmap (sigmoid) and the Gaussian target side by side on one shared
// colour scale with a colour bar, their difference on a diverging map, and the focal loss value.
#pragma once
#include <string>
#include <vector>

#include "renderers/views/view_common.hpp"

namespace td::render {

struct HeatmapView {
  int size = 0;                  // N: both grids are N x N, [x-cell][y-cell] (BevGrid convention)
  std::vector<float> predicted;  // sigmoid probabilities
  std::vector<float> target;     // Gaussian target; empty: only the prediction is drawn
  double focalLoss = -1;         // Eq. 12 (studio/scene_service.hpp); < 0: not shown
  std::string title;
};

// The shared scale [min, max] over the prediction and the target (what the colour bar shows).
void heatmapRange(const HeatmapView& v, double& vmin, double& vmax);

// Draws one N x N grid into `r` (square, centred): cell (i, j) at row N-1-i, column N-1-j, so x
// (forward) points up and y (left) points left, as in the BEV view.
void drawGrid(ImDrawList& dl, const Rect& r, int n, const std::vector<float>& values, Colormap map,
              double vmin, double vmax, unsigned alpha = 255);

// Where drawHeatmap puts its grids in `r`: the squares of prediction, target and difference (one
// when there is no target), left to right, each followed by room for its colour bar (prediction
// and target share the bar after the target). For read-outs under the mouse.
std::vector<Rect> heatmapGrids(const Rect& r, const HeatmapView& view, const Style& style);

void drawHeatmap(ImDrawList& dl, const Rect& r, const HeatmapView& view, const Style& style);

}  // namespace td::render
