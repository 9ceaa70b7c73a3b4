// A small multi-series line plot drawn into an ImDrawList (Debian has no ImPlot): round ticks with
// gridlines, one y axis per unit (left and right: a loss of ~400 and a PDMS in [0, 1] never share a
// scale), a legend, an optional vertical cursor, and the value of the series under the mouse.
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
  int axis = 0;  // 0: the left y axis, 1: the right one
};

struct PlotOptions {
  std::string title, xLabel;
  double cursorX = -1e300;  // draw a vertical line here when in range
  bool logY = false;                  // the left axis on a log scale (the right one stays linear)
  bool integerX = false;              // x ticks on whole numbers only (denoising steps)
  std::string yLabel[2];              // unit of each axis ("m", "loss", "PDMS")
};

// Round tick values covering [lo, hi], about `count` of them (1, 2 or 5 times a power of ten apart).
std::vector<double> niceTicks(double lo, double hi, int count);

// Data range over all series (y through log10 when logY); returns false when there is no point.
bool plotRange(const std::vector<PlotSeries>& series, bool logY, double& x0, double& x1, double& y0,
               double& y1, int axis = -1);  // axis -1: every series
// Where drawPlot puts the axes and the legend's box inside `r`: the legend beside the axes when `r`
// is wide enough, else in rows above them; in both cases outside the axes, off the data.
struct PlotLayout {
  td::render::Rect axes, legend;  // legend.w == 0: no legend (no series)
  bool legendBeside = false;
  int legendRows = 0, legendCols = 0;
  float entryWidth = 0;
};
PlotLayout plotLayout(const td::render::Rect& r, const std::vector<PlotSeries>& series,
                      const PlotOptions& opt, const td::render::Style& style);
void drawPlot(ImDrawList& dl, const td::render::Rect& r, const std::vector<PlotSeries>& series,
              const PlotOptions& opt, const td::render::Style& style, ImVec2 mouse);

}  // namespace td::panels
