// Shared drawing helpers of the renderer views (colour bars, legends, scale bars, text).
#include "renderers/views/view_common.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace td::render {

Rect Rect::inset(float m) const {
  Rect r{x + m, y + m, std::max(0.0f, w - 2 * m), std::max(0.0f, h - 2 * m)};
  return r;
}

ImU32 toImU32(const Rgb8& c, unsigned alpha) {
  return IM_COL32(c[0], c[1], c[2], alpha);
}

ImU32 colormapU32(Colormap map, double t, unsigned alpha) {
  return toImU32(colormapRgb(map, t), alpha);
}

ImU32 withAlpha(ImU32 c, unsigned alpha) {
  return (c & ~IM_COL32_A_MASK) | (ImU32(std::min(alpha, 255u)) << IM_COL32_A_SHIFT);
}

ImU32 categoricalColor(int i, unsigned alpha) {
  // Golden-angle hue steps keep consecutive samples far apart on the hue circle.
  const float h = std::fmod(0.08f + 0.381966f * float(i), 1.0f);
  float r, g, b;
  ImGui::ColorConvertHSVtoRGB(h, 0.65f, 0.95f, r, g, b);
  return IM_COL32(int(r * 255 + 0.5f), int(g * 255 + 0.5f), int(b * 255 + 0.5f), alpha);
}

namespace {
float fontSize(const Style& s, float scale) {
  return ImGui::GetFontSize() * s.fontScale * scale;
}
}  // namespace

ImVec2 textSize(const Style& s, const std::string& text, float scale) {
  const float fs = fontSize(s, scale);
  return ImGui::GetFont()->CalcTextSizeA(fs, 1e9f, 0.0f, text.c_str());
}

void drawText(ImDrawList& dl, const Style& s, ImVec2 pos, ImU32 color, const std::string& text,
              ImVec2 anchor, float scale) {
  const ImVec2 sz = textSize(s, text, scale);
  const ImVec2 p{std::round(pos.x - anchor.x * sz.x), std::round(pos.y - anchor.y * sz.y)};
  dl.AddText(ImGui::GetFont(), fontSize(s, scale), p, color, text.c_str());
}

std::string fitText(const Style& s, const std::string& text, float maxWidth, float scale) {
  if (textSize(s, text, scale).x <= maxWidth) return text;
  // Longest prefix that fits with the ellipsis (binary search: the width grows with the length).
  size_t lo = 0, hi = text.size();
  while (lo < hi) {
    const size_t mid = (lo + hi + 1) / 2;
    if (textSize(s, text.substr(0, mid) + "...", scale).x <= maxWidth)
      lo = mid;
    else
      hi = mid - 1;
  }
  if (lo == 0 && textSize(s, "...", scale).x > maxWidth) return "";
  return text.substr(0, lo) + "...";
}

void drawTitle(ImDrawList& dl, const Style& s, const Rect& r, const std::string& title) {
  drawText(dl, s, {r.x + 6, r.y + 4}, s.text, fitText(s, title, r.w - 12));
}

std::string formatValue(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

float colorBarWidth(const Style& s, const ColorBar& bar) {
  float lw = 0;
  for (double v : {bar.vmin, 0.5 * (bar.vmin + bar.vmax), bar.vmax})
    lw = std::max(lw, textSize(s, formatValue(v)).x);
  return 14.0f + 6.0f + lw + 4.0f;
}

void drawColorBar(ImDrawList& dl, const Style& s, const Rect& r, const ColorBar& bar) {
  const float barW = 14.0f;
  const float top = std::round(r.y), bottom = std::round(r.y + r.h);
  const float x0 = std::round(r.x), x1 = x0 + barW;
  const int rows = std::max(1, int(bottom - top));
  // One filled row per pixel: row 0 (top) is t = 1 (vmax), the last row t = 0 (vmin).
  for (int i = 0; i < rows; ++i) {
    const double t = rows == 1 ? 1.0 : 1.0 - double(i) / double(rows - 1);
    dl.AddRectFilled({x0, top + i}, {x1, top + i + 1}, colormapU32(bar.map, t));
  }
  dl.AddRect({x0 - 1, top - 1}, {x1 + 1, bottom + 1}, s.dimText);
  const double vals[3] = {bar.vmax, 0.5 * (bar.vmin + bar.vmax), bar.vmin};
  const float ys[3] = {top, 0.5f * (top + bottom), bottom};
  const float anchors[3] = {0.0f, 0.5f, 1.0f};
  for (int i = 0; i < 3; ++i) {
    dl.AddLine({x1, ys[i]}, {x1 + 4, ys[i]}, s.dimText);
    drawText(dl, s, {x1 + 6, ys[i]}, s.text, formatValue(vals[i]), {0, anchors[i]});
  }
  if (!bar.label.empty()) drawText(dl, s, {x0, top - 4}, s.dimText, bar.label, {0, 1});
}

void drawLegend(ImDrawList& dl, const Style& s, const Rect& r,
                const std::vector<LegendEntry>& entries) {
  if (entries.empty()) return;
  const float line = textSize(s, "Ag").y + 3;
  float w = 0;
  for (const auto& e : entries) w = std::max(w, textSize(s, e.label).x);
  const float boxW = w + 34, boxH = line * entries.size() + 8;
  // Below the title row (drawTitle), so a narrow view never puts the legend over its title.
  const ImVec2 p0{r.x + r.w - boxW - 6, r.y + textSize(s, "Ag").y + 10};
  dl.AddRectFilled(p0, {p0.x + boxW, p0.y + boxH}, withAlpha(s.panel, 220), 3.0f);
  dl.AddRect(p0, {p0.x + boxW, p0.y + boxH}, s.grid, 3.0f);
  for (size_t i = 0; i < entries.size(); ++i) {
    const float y = p0.y + 4 + line * i + 0.5f * line;
    const auto& e = entries[i];
    if (e.dashed)
      drawDashedPolyline(dl, {{p0.x + 6, y}, {p0.x + 24, y}}, e.color, 2.0f, 4.0f, 3.0f);
    else
      dl.AddLine({p0.x + 6, y}, {p0.x + 24, y}, e.color, 2.5f);
    drawText(dl, s, {p0.x + 29, y}, s.text, e.label, {0, 0.5f});
  }
}

double scaleBarMetres(double pixelsPerMetre, float widthPx) {
  const double want = 0.2 * widthPx / std::max(pixelsPerMetre, 1e-9);
  const double p = std::pow(10.0, std::floor(std::log10(want)));
  double best = p;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p <= want) best = m * p;
  return best;
}

void drawScaleBar(ImDrawList& dl, const Style& s, const Rect& r, double pixelsPerMetre) {
  const double metres = scaleBarMetres(pixelsPerMetre, r.w);
  const float len = float(metres * pixelsPerMetre);
  const ImVec2 a{std::round(r.x + 12), std::round(r.y + r.h - 14)};
  const ImVec2 b{a.x + len, a.y};
  dl.AddRectFilled({a.x - 4, a.y - 18}, {b.x + 4, a.y + 6}, withAlpha(s.panel, 200), 2.0f);
  dl.AddLine(a, b, s.text, 2.0f);
  dl.AddLine({a.x, a.y - 4}, {a.x, a.y + 4}, s.text, 2.0f);
  dl.AddLine({b.x, b.y - 4}, {b.x, b.y + 4}, s.text, 2.0f);
  drawText(dl, s, {0.5f * (a.x + b.x), a.y - 3}, s.text, formatValue(metres) + " m", {0.5f, 1.0f});
}

void drawDashedPolyline(ImDrawList& dl, const std::vector<ImVec2>& pts, ImU32 color, float width,
                        float dash, float gap) {
  float phase = 0;  // distance into the current dash+gap period, carried across segments
  const float period = dash + gap;
  for (size_t i = 1; i < pts.size(); ++i) {
    const ImVec2 a = pts[i - 1], b = pts[i];
    const float dx = b.x - a.x, dy = b.y - a.y, len = std::sqrt(dx * dx + dy * dy);
    float t = 0;
    while (t < len) {
      const float inPeriod = std::fmod(phase + t, period);
      const float step = inPeriod < dash ? std::min(dash - inPeriod, len - t)
                                         : std::min(period - inPeriod, len - t);
      if (inPeriod < dash && len > 0) {
        const float t1 = t + step;
        dl.AddLine({a.x + dx * t / len, a.y + dy * t / len},
                   {a.x + dx * t1 / len, a.y + dy * t1 / len}, color, width);
      }
      t += std::max(step, 1e-3f);
    }
    phase = std::fmod(phase + len, period);
  }
}

}  // namespace td::render
