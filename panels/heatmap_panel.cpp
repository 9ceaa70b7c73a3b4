// Heatmaps panel: predicted (sigmoid) vs Gaussian target on one scale, their difference, colour
// bars, the focal loss, and the value of both grids under the cursor.
#include <algorithm>
#include <cmath>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/render_cache.hpp"
#include "renderers/views/heatmap_view.hpp"

namespace td::panels {

namespace R = td::render;

// The cell (i = x-cell, j = y-cell) under `mouse` in a drawHeatmap of `r` with `panes` panes, or
// false. Mirrors renderers/views/heatmap_view.cpp's layout: a title row, then equal panes whose
// square grid sits left of the colour bar, x (forward) up and y (left) to the left.
bool heatmapCellAt(const R::Rect& r, const R::HeatmapView& v, const R::Style& s, ImVec2 mouse,
                   int& ci, int& cj) {
  if (v.size <= 0) return false;
  double vmin, vmax;
  R::heatmapRange(v, vmin, vmax);
  const bool hasTarget = v.target.size() == v.predicted.size() && !v.target.empty();
  const int panes = hasTarget ? 3 : 1;
  const float head = R::textSize(s, "Ag").y + 10;
  double dmax = 1e-9;
  for (size_t i = 0; hasTarget && i < v.predicted.size(); ++i)
    dmax = std::max(dmax, double(std::fabs(v.predicted[i] - v.target[i])));
  const float barW =
      std::max(R::colorBarWidth(s, R::ColorBar{s.sequential, vmin, vmax, "p"}),
               R::colorBarWidth(s, R::ColorBar{s.diverging, -dmax, dmax, "pred - target"}));
  const R::Rect body{r.x, r.y + head, r.w, r.h - head - (v.focalLoss >= 0 ? head : 0)};
  const float paneW = body.w / panes;
  for (int p = 0; p < panes; ++p) {
    const R::Rect pane{body.x + p * paneW, body.y, paneW, body.h};
    const R::Rect sq =
        R::squareIn({pane.x + 6, pane.y + head, pane.w - barW - 18, pane.h - head - 6});
    if (!sq.contains(mouse) || sq.w <= 0) continue;
    const int row = std::clamp(int((mouse.y - sq.y) / sq.h * v.size), 0, v.size - 1);
    const int col = std::clamp(int((mouse.x - sq.x) / sq.w * v.size), 0, v.size - 1);
    ci = v.size - 1 - row;
    cj = v.size - 1 - col;
    return true;
  }
  return false;
}

namespace {
class HeatmapPanel : public Panel {
 public:
  const char* name() const override { return "Heatmaps"; }
  void draw(const Session& s, Intents&, PanelContext& ctx) override {
    setDefaultWindow(name());
    if (!beginCanvasWindow(name(), &open)) return endCanvasWindow();
    Canvas cv = beginCanvas("canvas");
    const int m = firstPlanModel(s);
    if (m < 0) return endCanvasWindow();
    const auto& run = *s.plan(m)->run;
    R::HeatmapView h;
    h.size = run.heatmapSize;
    h.predicted = run.plan.heatmap;
    h.target = run.targetHeatmap;
    h.focalLoss = run.focalLoss;
    h.title = "BEV heatmap  " + run.name;
    if (h.size == 0) h.title = "BEV heatmap (this model has no heatmap branch)";
    m_cache.draw(*cv.dl, cv.rect, run.name + "@" + keyOf(&run) + "|" + keyOf(ctx.style.fontScale),
                 [&](ImDrawList& dl, const R::Rect& r) { R::drawHeatmap(dl, r, h, ctx.style); });
    int i, j;
    if (cv.hovered && heatmapCellAt(cv.rect, h, ctx.style, cv.mouse, i, j)) {
      const size_t c = size_t(i) * h.size + j;
      std::string t = "cell (" + std::to_string(i) + ", " + std::to_string(j) + ")  predicted " +
                      R::formatValue(h.predicted[c], 3);
      if (c < h.target.size()) t += "  target " + R::formatValue(h.target[c], 3);
      R::drawText(*cv.dl, ctx.style, {cv.mouse.x + 12, cv.mouse.y + 12}, ctx.style.text, t);
    }
    endCanvasWindow();
  }

 private:
  RenderCache m_cache{4};
};
}  // namespace

std::unique_ptr<Panel> makeHeatmapPanel() {
  return std::make_unique<HeatmapPanel>();
}

}  // namespace td::panels
