// Widget id paths for scripted input (see probe.hpp).
#include "panels/probe.hpp"

#include <imgui_internal.h>

namespace td::panels {

namespace {
std::map<std::string, td::render::Rect>& building() {
  static std::map<std::string, td::render::Rect> m;
  return m;
}
std::map<std::string, td::render::Rect>& finished() {
  static std::map<std::string, td::render::Rect> m;
  return m;
}
}  // namespace

std::string currentWindowName() {
  const ImGuiWindow* w = ImGui::GetCurrentWindowRead();
  if (!w) return "";
  std::string name = w->Name;
  const auto hash = name.find("##");
  return hash == std::string::npos ? name : name.substr(0, hash);
}

void probeRect(const std::string& id, const td::render::Rect& r) {
  building()[currentWindowName() + "/" + id] = r;
}

void probe(const std::string& id) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  probeRect(id, {a.x, a.y, b.x - a.x, b.y - a.y});
}

const std::map<std::string, td::render::Rect>& probes() {
  return finished();
}

void swapProbes() {
  finished().swap(building());
  building().clear();
}

}  // namespace td::panels
