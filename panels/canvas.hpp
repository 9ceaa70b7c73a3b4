// A custom-drawn area inside a panel: an invisible button over the rest of the window (so it takes
// mouse input and hover), probed under "<window>/<id>" for scripted input.
#pragma once
#include <imgui.h>

#include <string>

#include "app/session.hpp"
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

// The first usable plan's model slot (-1 if none).
int firstPlanModel(const td::app::Session& s);

}  // namespace td::panels
