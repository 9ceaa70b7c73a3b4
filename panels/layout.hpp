// The studio's tiling layout, computed from the display size so that every panel fits between the
// menu bar and the status bar without overlapping: three columns (browser/metrics, BEV/attention,
// cameras/heatmaps/timeline); the panels that open on demand (compare, what-if, training curves,
// export) float centred over the grid, cascaded, inside the screen. The windows reflow onto it
// whenever the display size changes, on View > Reset layout, and when a saved layout (imgui.ini)
// puts a window off screen or tiles on top of each other; in between the user may move them.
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

// Before a panel's Begin: its tile (or floating rectangle) for the current display, applied when
// the layout reflows this frame (else only on the window's first use), with its minimum size.
void placeWindow(const char* name);
// Frame start, after ImGui::NewFrame: decides whether this frame reflows (display size changed
// since the last frame, a reset was asked, or the last check found the layout broken).
void beginLayoutFrame();
void requestLayoutReset();
// True when the windows `rects` (title -> rectangle; the tiled panels among them) all lie inside
// the work area of `display` and no two tiled ones overlap by more than a pixel.
bool layoutValid(const std::map<std::string, td::render::Rect>& rects, ImVec2 display,
                 float menuHeight, float statusHeight);
// The smallest size a tiled panel shrinks to (title bar plus one line).
ImVec2 minimumPanelSize();

}  // namespace td::panels
