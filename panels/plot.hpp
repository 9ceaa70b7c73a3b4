// A small multi-series line plot drawn into an ImDrawList (Debian has no ImPlot): axes with min/max
// labels, a legend, an optional vertical cursor, and the value of the series under the mouse.
#pragma once
#include <imgui.h>

#include <string>
#include <utility>
#include <vector>

#include "renderers/views/view_common.hpp"

namespace td::panels {

struct PlotSeries {
  std::string label;
  std::vector<std::pair<double, double>> points;  // (x, y), x ascending
  ImU32 color = IM_COL32(255, 255, 255, 255);
};

struct PlotOptions {
  std::string title, xLabel;
  double cursorX = -1e300;  // draw a vertical line here when in range
  bool logY = false;
};

// Data range over all series (y through log10 when logY); returns false when there is no point.
bool plotRange(const std::vector<PlotSeries>& series, bool logY, double& x0, double& x1, double& y0,
               double& y1);
void drawPlot(ImDrawList& dl, const td::render::Rect& r, const std::vector<PlotSeries>& series,
              const PlotOptions& opt, const td::render::Style& style, ImVec2 mouse);

}  // namespace td::panels
