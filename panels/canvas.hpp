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
// A panel window whose canvases paint themselves opaquely (views start with their background):
// ImGui's window background is drawn only around them, not under them. On llvmpipe the frame is
// fill-bound (half the pixels per frame at 800x450 took a third of the time), and a blended
// background under a canvas that covers it is wasted. Use instead of ImGui::Begin / ImGui::End
// (every End of such a window); same pixels as a plain window.
bool beginCanvasWindow(const char* name, bool* open);
void endCanvasWindow();
// Inside a canvas window: `r` (screen pixels) is painted opaquely this frame.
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
