// A custom-drawn area inside a panel: an invisible button over the rest of the window (so it takes
// mouse input and hover), probed under "<window>/<id>" for scripted input.
#pragma once
#include <imgui.h>

#include <string>

#include "renderers/figure/figure.hpp"
#include "renderers/views/view_common.hpp"

namespace td::panels {

struct Canvas {
  td::render::Rect rect;
  ImDrawList* dl = nullptr;
  bool hovered = false, active = false, clicked = false;
  ImVec2 mouse;
};
// `height` <= 0: all the remaining height (at least 40 px).
Canvas beginCanvas(const std::string& id, float height = 0);
// A panel's window (the panel base opens every panel with these instead of ImGui::Begin / End):
// ImGui's window background is drawn by us, around the window's opaque canvases instead of under
// them, and marked as the frame's clear colour (renderers/imgui/draw_passes.hpp), so a frame with
// nothing beneath the window skips it altogether. On llvmpipe the frame's cost is the pixels it
// shades (docs/results.md, issue 19); a blended background under a canvas that covers it, or over
// a clear of the same colour, is wasted. Same pixels as a plain window (the studio's window
// background is opaque and equal to the clear colour).
bool beginPanelWindow(const char* name, bool* open);
void endPanelWindow();
// Inside a panel window: `r` (screen pixels) is painted opaquely this frame.
void markOpaque(const td::render::Rect& r);

// Before a checkbox labelled `label`: ImGui::SameLine() when it still fits on the current row,
// else nothing (the checkbox wraps to the next row instead of running past the window's edge).
void sameLineIfFits(const char* label, bool first = false);

// Zoom/pan of a BEV camera from one canvas's mouse input (the wheel zooms about the cursor, a
// right-drag pans); returns true when `camera` changed. Shared by every BEV-like panel.
bool bevNavigate(const Canvas& c, td::render::figure::BevCamera& camera);
// Ego-frame coordinates (x forward, y left) of the mouse in a BEV canvas.
ImVec2 bevPoint(const Canvas& c, const td::render::figure::BevCamera& camera);

}  // namespace td::panels
