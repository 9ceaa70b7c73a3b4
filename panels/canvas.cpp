// Custom-drawn panel areas (see canvas.hpp).
#include "panels/canvas.hpp"

#include <algorithm>

#include "panels/probe.hpp"

namespace td::panels {

Canvas beginCanvas(const std::string& id, float height) {
  Canvas c;
  const ImVec2 p = ImGui::GetCursorScreenPos();
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  const float w = std::max(40.0f, avail.x);
  const float h = height > 0 ? height : std::max(40.0f, avail.y);
  ImGui::InvisibleButton(id.c_str(), ImVec2(w, h),
                         ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight);
  probe(id);
  c.rect = {p.x, p.y, w, h};
  c.dl = ImGui::GetWindowDrawList();
  c.hovered = ImGui::IsItemHovered();
  c.active = ImGui::IsItemActive();
  c.clicked = ImGui::IsItemClicked(ImGuiMouseButton_Left);
  c.mouse = ImGui::GetIO().MousePos;
  return c;
}

int firstPlanModel(const td::app::Session& s) {
  for (int m = 0; m < int(s.models().size()); ++m)
    if (s.plan(m) && s.plan(m)->run) return m;
  return -1;
}

}  // namespace td::panels
