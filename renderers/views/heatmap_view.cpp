// The heatmap view: prediction | target | difference with colour bars and the focal loss.
#include "renderers/views/heatmap_view.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"

namespace td::render {

double gaussianFocalLoss(const std::vector<float>& prob, const std::vector<float>& target,
                         double alpha, double gamma) {
  if (prob.size() != target.size())
    throw td::engine::Error("focal loss: prediction and target sizes differ");
  double sum = 0;
  int positives = 0;
  for (size_t i = 0; i < prob.size(); ++i) {
    const double p = std::clamp(double(prob[i]), 1e-4, 1.0 - 1e-4);
    const double y = target[i];
    if (y >= 1.0) {
      sum += std::pow(1 - p, alpha) * std::log(p);
      ++positives;
    } else {
      sum += std::pow(1 - y, gamma) * std::pow(p, alpha) * std::log(1 - p);
    }
  }
  return -sum / std::max(positives, 1);
}

void heatmapRange(const HeatmapView& v, double& vmin, double& vmax) {
  vmin = 1e300;
  vmax = -1e300;
  for (const auto* a : {&v.predicted, &v.target})
    for (float x : *a) vmin = std::min(vmin, double(x)), vmax = std::max(vmax, double(x));
  if (vmin > vmax) vmin = 0, vmax = 1;
  if (vmax - vmin < 1e-9) vmax = vmin + 1e-9;
}

Rect squareIn(const Rect& r) {
  const float s = std::floor(std::min(r.w, r.h));
  return Rect{std::round(r.x + 0.5f * (r.w - s)), std::round(r.y + 0.5f * (r.h - s)), s, s};
}

void drawGrid(ImDrawList& dl, const Rect& r, int n, const std::vector<float>& values, Colormap map,
              double vmin, double vmax, unsigned alpha) {
  if (n <= 0 || values.size() != size_t(n) * n) return;
  const float c = r.w / n;
  const double span = std::max(vmax - vmin, 1e-12);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float x = r.x + (n - 1 - j) * c, y = r.y + (n - 1 - i) * c;
      dl.AddRectFilled({x, y}, {x + c, y + c},
                       colormapU32(map, (values[size_t(i) * n + j] - vmin) / span, alpha));
    }
}

void drawHeatmap(ImDrawList& dl, const Rect& r, const HeatmapView& v, const Style& s) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), s.background);
  double vmin, vmax;
  heatmapRange(v, vmin, vmax);
  const bool hasTarget = v.target.size() == v.predicted.size() && !v.target.empty();
  const int panes = hasTarget ? 3 : 1;
  const float head = textSize(s, "Ag").y + 10;
  ColorBar shared{s.sequential, vmin, vmax, "p"};
  std::vector<float> diff;
  double dmax = 1e-9;
  if (hasTarget) {
    diff.resize(v.predicted.size());
    for (size_t i = 0; i < diff.size(); ++i) {
      diff[i] = v.predicted[i] - v.target[i];
      dmax = std::max(dmax, double(std::fabs(diff[i])));
    }
  }
  ColorBar diverging{s.diverging, -dmax, dmax, "pred - target"};
  const float barW = std::max(colorBarWidth(s, shared), colorBarWidth(s, diverging));
  Rect body{r.x, r.y + head, r.w, r.h - head - (v.focalLoss >= 0 ? head : 0)};
  const float paneW = body.w / panes;
  const char* names[3] = {"predicted (sigmoid)", "target (Gaussian)", "difference"};
  for (int p = 0; p < panes; ++p) {
    Rect pane{body.x + p * paneW, body.y, paneW, body.h};
    Rect gridArea{pane.x + 6, pane.y + head, pane.w - barW - 18, pane.h - head - 6};
    const Rect sq = squareIn(gridArea);
    drawText(dl, s, {sq.x, pane.y + 4}, s.text, names[p]);
    const ColorBar& bar = p == 2 ? diverging : shared;
    drawGrid(dl, sq, v.size,
             p == 0   ? v.predicted
             : p == 1 ? v.target
                      : diff,
             bar.map, bar.vmin, bar.vmax);
    dl.AddRect({sq.x - 1, sq.y - 1}, {sq.x + sq.w + 1, sq.y + sq.h + 1}, s.grid);
    // Ego marker at the grid centre (the rear axle is the corner of the four centre cells).
    const ImVec2 c = sq.centre();
    dl.AddTriangleFilled({c.x, c.y - 5}, {c.x - 3, c.y + 3}, {c.x + 3, c.y + 3}, s.ego);
    if (p == 0 && panes == 3)
      continue;  // prediction and target share the one bar drawn after the target
    drawColorBar(dl, s, Rect{sq.x + sq.w + 8, sq.y + 12, barW, sq.h - 12}, bar);
  }
  if (v.focalLoss >= 0)
    drawText(dl, s, {r.x + 6, r.y + r.h - 4}, s.text,
             "focal loss (Eq. 12): " + formatValue(v.focalLoss, 4), {0, 1});
  drawTitle(dl, s, r, v.title.empty() ? "BEV heatmap" : v.title);
  dl.PopClipRect();
}

}  // namespace td::render
