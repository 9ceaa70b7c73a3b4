// Shared pieces of the renderer views: target rectangles, style, colours, colour bars, legends,
// scale bars. Everything draws into an ImDrawList from plain values (no globals, no widgets).
#pragma once
#include <imgui.h>

#include <string>
#include <vector>

#include "renderers/color/colormap.hpp"

namespace td::render {

// A target rectangle in pixels (x right, y down), as the window, a snapshot or a figure gives it.
struct Rect {
  float x = 0, y = 0, w = 0, h = 0;
  ImVec2 min() const { return {x, y}; }
  ImVec2 max() const { return {x + w, y + h}; }
  ImVec2 centre() const { return {x + 0.5f * w, y + 0.5f * h}; }
  bool contains(ImVec2 p) const { return p.x >= x && p.x <= x + w && p.y >= y && p.y <= y + h; }
  // The rectangle shrunk by `m` pixels on every side (never negative).
  Rect inset(float m) const;
};

// Colours and sizes every view shares; one Style per figure so a recipe can restyle all views.
struct Style {
  ImU32 background = IM_COL32(22, 24, 28, 255);
  ImU32 panel = IM_COL32(32, 35, 41, 255);
  ImU32 text = IM_COL32(230, 232, 236, 255);
  ImU32 dimText = IM_COL32(150, 155, 165, 255);
  ImU32 grid = IM_COL32(60, 64, 72, 255);
  ImU32 target = IM_COL32(40, 220, 90, 255);  // ground-truth trajectory
  ImU32 chosen = IM_COL32(255, 70, 60, 255);  // the chosen plan
  ImU32 ego = IM_COL32(255, 255, 255, 255);
  ImU32 annotation = IM_COL32(240, 190, 60, 255);  // eval-only layers
  float lineWidth = 2.0f;
  float sampleLineWidth = 1.5f;
  float fontScale = 1.0f;  // text size multiplier (the font is ImGui's default 13 px)
  Colormap sequential = Colormap::kViridis;
  Colormap diverging = Colormap::kCoolWarm;
};

ImU32 toImU32(const Rgb8& c, unsigned alpha = 255);
// The colormap at t in [0, 1] as a packed ImGui colour.
ImU32 colormapU32(Colormap map, double t, unsigned alpha = 255);
// A categorical colour for sample i (golden-angle hue walk, so neighbours differ).
ImU32 categoricalColor(int i, unsigned alpha = 255);
ImU32 withAlpha(ImU32 c, unsigned alpha);

// Text at `pos` in the style's font scale; `anchor` (0..1, 0..1) places it relative to its box.
void drawText(ImDrawList& dl, const Style& s, ImVec2 pos, ImU32 color, const std::string& text,
              ImVec2 anchor = {0, 0}, float scale = 1.0f);
ImVec2 textSize(const Style& s, const std::string& text, float scale = 1.0f);
// `text` cut to at most `maxWidth` pixels, ending in "..." when cut (a label never runs past its
// view or into its neighbour); "" when not even "..." fits.
std::string fitText(const Style& s, const std::string& text, float maxWidth, float scale = 1.0f);
// A title line at the top-left of `r`, cut to the view's width.
void drawTitle(ImDrawList& dl, const Style& s, const Rect& r, const std::string& title);

// A vertical colour bar in `r` for values [vmin, vmax] of `map`: the top pixel row is vmax, the
// bottom row vmin (so the ends match the data range), with tick labels at both ends and the middle.
struct ColorBar {
  Colormap map = Colormap::kViridis;
  double vmin = 0, vmax = 1;
  std::string label;
};
void drawColorBar(ImDrawList& dl, const Style& s, const Rect& r, const ColorBar& bar);
// Width a colour bar with its labels needs.
float colorBarWidth(const Style& s, const ColorBar& bar);

struct LegendEntry {
  ImU32 color;
  std::string label;
  bool dashed = false;
};
// A boxed legend anchored at the top-right corner of `r`.
void drawLegend(ImDrawList& dl, const Style& s, const Rect& r,
                const std::vector<LegendEntry>& entries);

// A metric scale bar at the bottom-left of `r` for `pixelsPerMetre`, of a round length (1/2/5·10^n
// m) near a fifth of the width.
void drawScaleBar(ImDrawList& dl, const Style& s, const Rect& r, double pixelsPerMetre);
// The round length drawScaleBar picks (exposed for tests).
double scaleBarMetres(double pixelsPerMetre, float widthPx);

// A polyline with dashes (ImGui has none).
void drawDashedPolyline(ImDrawList& dl, const std::vector<ImVec2>& pts, ImU32 color, float width,
                        float dash = 6.0f, float gap = 4.0f);

std::string formatValue(double v, int digits = 3);

}  // namespace td::render
