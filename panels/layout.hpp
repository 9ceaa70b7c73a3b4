// The studio's default window layout, computed from the display size so that on first start (no
// imgui.ini) every panel fits between the menu bar and the status bar without overlapping: three
// columns (browser/metrics, BEV/attention, cameras/heatmaps/timeline); the panels that open on
// demand (compare, what-if, training curves, export) float centred over the grid, cascaded,
// inside the screen.
#pragma once
#include <imgui.h>

#include <map>
#include <string>

#include "renderers/views/view_common.hpp"

namespace td::panels {

// Heights of the main menu bar and the status bar for the current ImGui style and font.
float menuBarHeight();
float statusBarHeight();

// Default rectangle of each panel (by window title) for a display of `size` with bars of the given
// heights. At 1600x900 the grid is 330 | 520 | 750 px wide.
std::map<std::string, td::render::Rect> defaultLayout(ImVec2 size, float menuHeight,
                                                      float statusHeight);

// SetNextWindowPos/Size (first use only) from defaultLayout for the current display.
void setDefaultWindow(const char* name);

}  // namespace td::panels
