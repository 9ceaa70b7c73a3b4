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

// The cell (i = x-cell, j = y-cell) under `mouse` in a drawHeatmap of `r`, or false: the grids are
// where renderers/views/heatmap_view.cpp puts them (heatmapGrids), x (forward) up and y (left) to
// the left.
bool heatmapCellAt(const R::Rect& r, const R::HeatmapView& v, const R::Style& s, ImVec2 mouse,
                   int& ci, int& cj) {
  for (const R::Rect& sq : R::heatmapGrids(r, v, s)) {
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
  void drawContent(const Session& s, CommandQueue&, const PanelContext& ctx) override {
    Canvas cv = beginCanvas("canvas");
    const int m = s.firstPlanModel();
    if (m < 0) return;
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
      // On a backing box, kept inside the canvas (it would leave the window at the right edge).
      const ImVec2 sz = R::textSize(ctx.style, t);
      const ImVec2 at{std::min(cv.mouse.x + 12, cv.rect.x + cv.rect.w - sz.x - 6),
                      std::min(cv.mouse.y + 12, cv.rect.y + cv.rect.h - sz.y - 4)};
      cv.dl->AddRectFilled({at.x - 4, at.y - 2}, {at.x + sz.x + 4, at.y + sz.y + 2},
                           R::withAlpha(ctx.style.panel, 235));
      R::drawText(*cv.dl, ctx.style, at, ctx.style.text, t);
    }
  }

 private:
  RenderCache m_cache{4};
};
}  // namespace

std::unique_ptr<Panel> makeHeatmapPanel() {
  return std::make_unique<HeatmapPanel>();
}

}  // namespace td::panels
