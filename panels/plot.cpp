// Multi-series line plot (see plot.hpp).
#include "panels/plot.hpp"

#include <algorithm>
#include <cmath>

namespace td::panels {

namespace R = td::render;

bool plotRange(const std::vector<PlotSeries>& series, bool logY, double& x0, double& x1, double& y0,
               double& y1) {
  bool any = false;
  for (const auto& s : series)
    for (const auto& [x, yRaw] : s.points) {
      if (logY && yRaw <= 0) continue;
      const double y = logY ? std::log10(yRaw) : yRaw;
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      if (!any) x0 = x1 = x, y0 = y1 = y, any = true;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  if (any && x1 == x0) x0 -= 0.5, x1 += 0.5;
  if (any && y1 == y0) y0 -= 0.5, y1 += 0.5;
  return any;
}

void drawPlot(ImDrawList& dl, const R::Rect& r, const std::vector<PlotSeries>& series,
              const PlotOptions& opt, const R::Style& st, ImVec2 mouse) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), st.panel);
  if (!opt.title.empty()) R::drawText(dl, st, {r.x + 6, r.y + 3}, st.text, opt.title);
  double x0, x1, y0, y1;
  if (!plotRange(series, opt.logY, x0, x1, y0, y1)) {
    R::drawText(dl, st, r.centre(), st.dimText, "no data", {0.5f, 0.5f});
    dl.PopClipRect();
    return;
  }
  const R::Rect a{r.x + 52, r.y + 20, r.w - 60, r.h - 40};
  dl.AddRect(a.min(), a.max(), st.grid);
  auto px = [&](double x, double y) {
    return ImVec2(float(a.x + (x - x0) / (x1 - x0) * a.w),
                  float(a.y + a.h - (y - y0) / (y1 - y0) * a.h));
  };
  auto fmtY = [&](double y) { return R::formatValue(opt.logY ? std::pow(10.0, y) : y, 3); };
  R::drawText(dl, st, {a.x - 4, a.y}, st.dimText, fmtY(y1), {1, 0});
  R::drawText(dl, st, {a.x - 4, a.y + a.h}, st.dimText, fmtY(y0), {1, 1});
  R::drawText(dl, st, {a.x, a.y + a.h + 2}, st.dimText, R::formatValue(x0, 4));
  R::drawText(dl, st, {a.x + a.w, a.y + a.h + 2}, st.dimText, R::formatValue(x1, 4), {1, 0});
  if (!opt.xLabel.empty())
    R::drawText(dl, st, {a.x + 0.5f * a.w, a.y + a.h + 2}, st.dimText, opt.xLabel, {0.5f, 0});
  if (opt.cursorX >= x0 && opt.cursorX <= x1) {
    const float cx = px(opt.cursorX, y0).x;
    dl.AddLine({cx, a.y}, {cx, a.y + a.h}, IM_COL32(255, 255, 0, 160), 1.0f);
  }
  float ly = a.y + 4;
  for (const auto& s : series) {
    std::vector<ImVec2> pts;
    for (const auto& [x, y] : s.points)
      if (!opt.logY || y > 0) pts.push_back(px(x, opt.logY ? std::log10(y) : y));
    if (pts.size() == 1) dl.AddCircleFilled(pts[0], 3, s.color);
    if (pts.size() > 1) dl.AddPolyline(pts.data(), int(pts.size()), s.color, 0, 1.5f);
    R::drawText(dl, st, {a.x + a.w - 4, ly}, s.color, s.label, {1, 0});
    ly += R::textSize(st, "Ag").y + 2;
  }
  // Value under the mouse: the nearest point in x of each series.
  if (a.contains(mouse)) {
    const double mx = x0 + (mouse.x - a.x) / a.w * (x1 - x0);
    std::string text = "x " + R::formatValue(mx, 4);
    for (const auto& s : series) {
      if (s.points.empty()) continue;
      auto it =
          std::min_element(s.points.begin(), s.points.end(), [&](const auto& p, const auto& q) {
            return std::fabs(p.first - mx) < std::fabs(q.first - mx);
          });
      text += "  " + s.label + " " + R::formatValue(it->second, 4);
    }
    R::drawText(dl, st, {a.x + 4, a.y + a.h - 4}, st.text, text, {0, 1});
  }
  dl.PopClipRect();
}

}  // namespace td::panels
