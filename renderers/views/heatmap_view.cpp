// The heatmap view: prediction | target | difference with colour bars and the focal loss.
#include "renderers/views/heatmap_view.hpp"

#include <algorithm>
#include <cmath>


namespace td::render {

void heatmapRange(const HeatmapView& v, double& vmin, double& vmax) {
  vmin = 1e300;
  vmax = -1e300;
  for (const auto* a : {&v.predicted, &v.target})
    for (float x : *a) vmin = std::min(vmin, double(x)), vmax = std::max(vmax, double(x));
  if (vmin > vmax) vmin = 0, vmax = 1;
  if (vmax - vmin < 1e-9) vmax = vmin + 1e-9;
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

namespace {
struct HeatmapLayout {
  ColorBar shared, diverging;
  std::vector<float> diff;
  float barW = 0, head = 0;
  std::vector<Rect> grids;
};

HeatmapLayout layoutHeatmap(const Rect& r, const HeatmapView& v, const Style& s) {
  HeatmapLayout L;
  double vmin, vmax;
  heatmapRange(v, vmin, vmax);
  const bool hasTarget = v.target.size() == v.predicted.size() && !v.target.empty();
  const int panes = hasTarget ? 3 : 1;
  L.head = textSize(s, "Ag").y + 10;
  L.shared = ColorBar{s.sequential, vmin, vmax, "p"};
  double dmax = 1e-9;
  if (hasTarget) {
    L.diff.resize(v.predicted.size());
    for (size_t i = 0; i < L.diff.size(); ++i) {
      L.diff[i] = v.predicted[i] - v.target[i];
      dmax = std::max(dmax, double(std::fabs(L.diff[i])));
    }
  }
  L.diverging = ColorBar{s.diverging, -dmax, dmax, ""};  // the pane's name says what it is
  L.barW = std::max(colorBarWidth(s, L.shared), colorBarWidth(s, L.diverging));
  // One shared bar after the target (or after the only grid) and one after the difference; the
  // squares get all the width that is left, so they stay as large as the view allows.
  const int bars = hasTarget ? 2 : 1;
  const float gap = 10;
  const Rect body{r.x + 6, r.y + 2 * L.head, r.w - 12,
                  r.h - 2 * L.head - (v.focalLoss >= 0 ? L.head : 6)};
  const float side = std::floor(std::max(
      0.0f, std::min((body.w - bars * (L.barW + gap) - (panes - 1) * gap) / panes, body.h)));
  float x = body.x;
  for (int p = 0; p < panes; ++p) {
    L.grids.push_back({x, body.y, side, side});
    x += side + gap;
    if (p >= 1 || panes == 1) x += L.barW + gap;  // the bar drawn right of this grid
  }
  return L;
}
}  // namespace

std::vector<Rect> heatmapGrids(const Rect& r, const HeatmapView& v, const Style& s) {
  if (v.size <= 0) return {};
  return layoutHeatmap(r, v, s).grids;
}

void drawHeatmap(ImDrawList& dl, const Rect& r, const HeatmapView& v, const Style& s) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), s.background);
  if (v.size <= 0 || v.predicted.size() != size_t(v.size) * v.size) {
    drawTitle(dl, s, r, v.title.empty() ? "BEV heatmap" : v.title);
    dl.PopClipRect();
    return;
  }
  const HeatmapLayout L = layoutHeatmap(r, v, s);
  const int panes = int(L.grids.size());
  const char* names[3] = {"predicted (sigmoid)", "target (Gaussian)", "pred - target"};
  const char* shortNames[3] = {"pred", "target", "diff"};
  for (int p = 0; p < panes; ++p) {
    const Rect& sq = L.grids[size_t(p)];
    if (sq.w < 4) continue;
    // The pane's name above its grid, shortened when the long one would run into the next pane.
    const float room = sq.w + 8 + (p >= 1 || panes == 1 ? L.barW : 0.0f);
    const std::string name = textSize(s, names[p]).x <= room ? names[p] : shortNames[p];
    drawText(dl, s, {sq.x, sq.y - L.head + 4}, s.text, name);
    const ColorBar& bar = p == 2 ? L.diverging : L.shared;
    drawGrid(dl, sq, v.size,
             p == 0   ? v.predicted
             : p == 1 ? v.target
                      : L.diff,
             bar.map, bar.vmin, bar.vmax);
    dl.AddRect({sq.x - 1, sq.y - 1}, {sq.x + sq.w + 1, sq.y + sq.h + 1}, s.grid);
    // Ego marker at the grid centre (the rear axle is the corner of the four centre cells).
    const ImVec2 c = sq.centre();
    dl.AddTriangleFilled({c.x, c.y - 5}, {c.x - 3, c.y + 3}, {c.x + 3, c.y + 3}, s.ego);
    if (p == 0 && panes == 3) continue;  // prediction and target share the bar after the target
    drawColorBar(dl, s, Rect{sq.x + sq.w + 8, sq.y + 12, L.barW, std::max(8.0f, sq.h - 12)}, bar);
  }
  if (v.focalLoss >= 0)
    drawText(dl, s, {r.x + 6, r.y + r.h - 4}, s.text,
             "focal loss (Eq. 12): " + formatValue(v.focalLoss, 4), {0, 1});
  drawTitle(dl, s, r, v.title.empty() ? "BEV heatmap" : v.title);
  dl.PopClipRect();
}

}  // namespace td::render
