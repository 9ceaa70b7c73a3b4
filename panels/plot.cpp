// Multi-series line plot (see plot.hpp).
#include "panels/plot.hpp"

#include <algorithm>
#include <cmath>

namespace td::panels {

namespace R = td::render;

std::vector<double> niceTicks(double lo, double hi, int count) {
  std::vector<double> out;
  if (!(hi > lo) || count < 1) return out;
  const double raw = (hi - lo) / count, mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step)
    out.push_back(std::fabs(t) < 1e-12 * step ? 0.0 : t);
  return out;
}

bool plotRange(const std::vector<PlotSeries>& series, bool logY, double& x0, double& x1, double& y0,
               double& y1, int axis) {
  bool anyX = false, anyY = false;
  for (const auto& s : series) {
    const bool log = logY && s.axis == 0;
    for (const auto& [x, yRaw] : s.points) {
      if (log && yRaw <= 0) continue;
      const double y = log ? std::log10(yRaw) : yRaw;
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      if (!anyX) x0 = x1 = x, anyX = true;
      x0 = std::min(x0, x), x1 = std::max(x1, x);
      if (axis >= 0 && s.axis != axis) continue;
      if (!anyY) y0 = y1 = y, anyY = true;
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  }
  if (anyX && x1 == x0) x0 -= 0.5, x1 += 0.5;
  if (anyY && y1 == y0) y0 -= 0.5, y1 += 0.5;
  return anyX && anyY;
}

PlotLayout plotLayout(const R::Rect& r, const std::vector<PlotSeries>& series,
                      const PlotOptions& opt, const R::Style& st) {
  const float lineH = R::textSize(st, "Ag").y;
  bool have[2] = {false, false};
  for (const auto& s : series) have[s.axis == 1] |= !s.points.empty();
  // The legend: in a column of its own right of the axes, from under the title down, when the plot
  // is wide enough (so it covers neither the lines nor the x ticks), in as many columns as its
  // entries need to fit the height; else in rows across the plot above the axes.
  PlotLayout L;
  float entryW = 0;
  for (const auto& s : series) entryW = std::max(entryW, R::textSize(st, s.label).x);
  entryW += 8;
  L.entryWidth = entryW;
  const int n = int(series.size());
  const float legendTop = r.y + lineH + 6;
  float aboveH = 0;
  if (n > 0) {
    const int rowsFit = std::max(1, int((r.y + r.h - legendTop - 6) / (lineH + 2)));
    const int cols = (n + rowsFit - 1) / rowsFit;
    L.legendBeside = r.w >= 2.5f * float(cols) * entryW;
    if (L.legendBeside) {
      L.legendCols = cols;
      L.legendRows = (n + cols - 1) / cols;
      L.legend = {r.x + r.w - cols * entryW - 6, legendTop, cols * entryW,
                  L.legendRows * (lineH + 2) + 4};
    } else {
      L.legendCols = std::max(1, std::min(n, int((r.w - 12) / entryW)));
      L.legendRows = (n + L.legendCols - 1) / L.legendCols;
      L.legend = {r.x + 6, legendTop, L.legendCols * entryW, L.legendRows * (lineH + 2) + 4};
      aboveH = L.legend.h + 4;
    }
  }
  // Margins wide enough for the tick labels of each axis in use (and the legend column).
  const float left = 10 + R::textSize(st, "-0.000e+00").x * (have[0] ? 0.75f : 0.0f);
  const float right = 10 + R::textSize(st, "-0.000e+00").x * (have[1] ? 0.75f : 0.0f) +
                      (L.legendBeside ? L.legend.w + 8 : 0.0f);
  const float top =
      lineH + 8 + aboveH + (opt.yLabel[0].empty() && opt.yLabel[1].empty() ? 0 : lineH + 2);
  L.axes = {r.x + left, r.y + top, std::max(10.0f, r.w - left - right),
            std::max(10.0f, r.h - top - 2 * lineH - 8)};
  return L;
}

void drawPlot(ImDrawList& dl, const R::Rect& r, const std::vector<PlotSeries>& series,
              const PlotOptions& opt, const R::Style& st, ImVec2 mouse) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), st.panel);
  const float lineH = R::textSize(st, "Ag").y;
  if (!opt.title.empty()) R::drawText(dl, st, {r.x + 6, r.y + 3}, st.text, opt.title);
  bool used[2] = {false, false};
  for (const auto& s : series) used[s.axis == 1] |= !s.points.empty();
  double x0 = 0, x1 = 1, yr[2][2] = {{0, 1}, {0, 1}};
  bool have[2] = {false, false};
  for (int ax = 0; ax < 2; ++ax)
    if (used[ax]) have[ax] = plotRange(series, opt.logY, x0, x1, yr[ax][0], yr[ax][1], ax);
  if (!have[0] && !have[1]) {
    R::drawText(dl, st, r.centre(), st.dimText, "no data", {0.5f, 0.5f});
    dl.PopClipRect();
    return;
  }
  const PlotLayout L = plotLayout(r, series, opt, st);
  const R::Rect& a = L.axes;
  auto px = [&](double x) { return float(a.x + (x - x0) / (x1 - x0) * a.w); };
  auto py = [&](int ax, double y) {
    return float(a.y + a.h - (y - yr[ax][0]) / (yr[ax][1] - yr[ax][0]) * a.h);
  };
  const ImU32 gridCol = R::withAlpha(st.grid, 150);
  // x ticks and vertical gridlines.
  for (double t : niceTicks(x0, x1, std::max(2, int(a.w / 90)))) {
    if (opt.integerX && t != std::round(t)) continue;
    const float x = px(t);
    dl.AddLine({x, a.y}, {x, a.y + a.h}, gridCol);
    R::drawText(dl, st, {x, a.y + a.h + 3}, st.dimText, R::formatValue(t, 4), {0.5f, 0});
  }
  if (!opt.xLabel.empty())
    R::drawText(dl, st, {a.x + a.w, a.y + a.h + lineH + 5}, st.dimText, opt.xLabel, {1, 0});
  // y ticks of each axis; gridlines for the left one (or the right when alone).
  for (int ax = 0; ax < 2; ++ax) {
    if (!have[ax]) continue;
    const bool log = opt.logY && ax == 0;
    const bool grid = ax == 0 || !have[0];
    for (double t : niceTicks(yr[ax][0], yr[ax][1], std::max(2, int(a.h / 40)))) {
      const float y = py(ax, t);
      if (grid) dl.AddLine({a.x, y}, {a.x + a.w, y}, gridCol);
      const std::string label = R::formatValue(log ? std::pow(10.0, t) : t, 3);
      if (ax == 0)
        R::drawText(dl, st, {a.x - 4, y}, st.dimText, label, {1, 0.5f});
      else
        R::drawText(dl, st, {a.x + a.w + 4, y}, st.dimText, label, {0, 0.5f});
    }
    if (!opt.yLabel[ax].empty())
      R::drawText(dl, st, {ax == 0 ? a.x : a.x + a.w, a.y - 4}, st.dimText,
                  opt.yLabel[ax] + (log ? " (log)" : ""), {ax == 0 ? 0.0f : 1.0f, 1});
  }
  dl.AddRect(a.min(), a.max(), st.grid);
  if (opt.cursorX >= x0 && opt.cursorX <= x1) {
    const float cx = px(opt.cursorX);
    dl.AddLine({cx, a.y}, {cx, a.y + a.h}, IM_COL32(255, 255, 0, 160), 1.0f);
  }
  dl.PushClipRect(a.min(), a.max(), true);
  for (const auto& s : series) {
    const int ax = s.axis == 1;
    if (!have[ax]) continue;
    const bool log = opt.logY && ax == 0;
    std::vector<ImVec2> pts;
    for (const auto& [x, y] : s.points)
      if (!log || y > 0) pts.push_back({px(x), py(ax, log ? std::log10(y) : y)});
    if (pts.size() == 1) dl.AddCircleFilled(pts[0], 3, s.color);
    if (pts.size() > 1) dl.AddPolyline(pts.data(), int(pts.size()), s.color, 0, 1.5f);
  }
  dl.PopClipRect();
  // Legend on a backing box, beside or above the axes (plotLayout), never over the lines.
  if (L.legend.w > 0) {
    dl.AddRectFilled(L.legend.min(), L.legend.max(), R::withAlpha(st.panel, 220));
    for (int i = 0; i < int(series.size()); ++i) {
      const int col = L.legendBeside ? i / L.legendRows : i % L.legendCols;
      const int row = L.legendBeside ? i % L.legendRows : i / L.legendCols;
      R::drawText(dl, st, {L.legend.x + 4 + col * L.entryWidth, L.legend.y + 2 + row * (lineH + 2)},
                  series[size_t(i)].color, series[size_t(i)].label);
    }
  }
  // Value under the mouse: the nearest point in x of each series, on a backing box.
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
    const ImVec2 sz = R::textSize(st, text);
    const ImVec2 p0{a.x + 4, a.y + a.h - sz.y - 6};
    dl.AddRectFilled({p0.x - 2, p0.y - 2}, {p0.x + sz.x + 4, p0.y + sz.y + 2},
                     R::withAlpha(st.background, 235));
    R::drawText(dl, st, p0, st.text, text);
  }
  dl.PopClipRect();
}

}  // namespace td::panels
