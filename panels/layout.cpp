// Default window layout (see layout.hpp).
#include "panels/layout.hpp"

#include <algorithm>
#include <cmath>

namespace td::panels {

namespace R = td::render;

float menuBarHeight() {
  // ImGui's main menu bar: one line of the font plus the frame padding above and below.
  return ImGui::GetFontSize() + 2 * ImGui::GetStyle().FramePadding.y;
}

float statusBarHeight() {
  return ImGui::GetFrameHeight() + 4;  // panels/chrome.cpp drawStatusBar
}

std::map<std::string, R::Rect> defaultLayout(ImVec2 size, float menuH, float statusH) {
  const float top = std::ceil(menuH), bottom = std::floor(size.y - statusH);
  const float h = std::max(1.0f, bottom - top), w = std::max(1.0f, size.x);
  // Column widths and row heights as fractions of the 1600x900 design (330 | 520 | 750).
  const float c1 = std::round(w * 330.0f / 1600.0f), c2 = std::round(w * 520.0f / 1600.0f);
  const float x2 = c1, x3 = c1 + c2, c3 = w - x3;
  const float yMid = top + std::round(h * 0.65f);             // browser / BEV above, the rest below
  const float yCam = top + std::round((yMid - top) * 0.47f);  // cameras above heatmaps
  std::map<std::string, R::Rect> L;
  L["Scene browser"] = {0, top, c1, yMid - top};
  L["Metrics"] = {0, yMid, c1, bottom - yMid};
  L["BEV"] = {x2, top, c2, yMid - top};
  L["Attention"] = {x2, yMid, c2, bottom - yMid};
  L["Cameras"] = {x3, top, c3, yCam - top};
  L["Heatmaps"] = {x3, yCam, c3, yMid - yCam};
  L["Denoising timeline"] = {x3, yMid, c3, bottom - yMid};
  // Floating panels: their preferred size, shrunk to the work area, centred on it and cascaded by
  // 28 px each so that several open ones keep their title bars visible (clamped inside).
  auto floating = [&](const char* name, float fw, float fh, int i) {
    fw = std::min(fw, w - 20);
    fh = std::min(fh, h - 20);
    const float x = std::round(0.5f * (w - fw)) + 28.0f * i;
    const float y = std::round(top + 0.5f * (h - fh)) + 28.0f * i;
    L[name] = {std::min(x, w - fw), std::min(y, bottom - fh), fw, fh};
  };
  floating("Compare", 900, 500, 0);
  floating("What if", 560, 620, 1);
  floating("Training curves", 700, 400, 2);
  floating("Export", 440, 240, 3);
  return L;
}

void setDefaultWindow(const char* name) {
  const ImGuiIO& io = ImGui::GetIO();
  const auto L = defaultLayout(io.DisplaySize, menuBarHeight(), statusBarHeight());
  auto it = L.find(name);
  if (it == L.end()) return;
  ImGui::SetNextWindowPos(it->second.min(), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize({it->second.w, it->second.h}, ImGuiCond_FirstUseEver);
}

}  // namespace td::panels
