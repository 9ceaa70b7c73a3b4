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
// The first usable plan's model slot (-1 if none).
int firstPlanModel(const td::app::Session& s);

}  // namespace td::panels
