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

namespace {
struct LayoutState {
  const ImGuiContext* context = nullptr;  // the layout is per ImGui context (one per studio)
  ImVec2 lastDisplay{-1, -1};
  bool resetAsked = false;
  bool reflow = false;  // this frame
};
LayoutState g_layout;

bool tiled(const std::string& name) {
  for (const char* t : {"Scene browser", "Metrics", "BEV", "Attention", "Cameras", "Heatmaps",
                        "Denoising timeline"})
    if (name == t) return true;
  return false;
}
}  // namespace

ImVec2 minimumPanelSize() {
  return {std::max(32.0f, 4 * ImGui::GetFontSize()), ImGui::GetFrameHeight() * 2};
}

void beginLayoutFrame() {
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  if (g_layout.context != ImGui::GetCurrentContext()) {
    // A new studio: its first frame keeps a saved layout (imgui.ini) where it has one; the app
    // checks it once the windows exist (layoutValid) and asks for a reset if it does not fit.
    g_layout = LayoutState{};
    g_layout.context = ImGui::GetCurrentContext();
    g_layout.lastDisplay = d;
  }
  g_layout.reflow = g_layout.resetAsked || d.x != g_layout.lastDisplay.x || d.y != g_layout.lastDisplay.y;
  g_layout.resetAsked = false;
  g_layout.lastDisplay = d;
}

void requestLayoutReset() {
  g_layout.resetAsked = true;
}

void placeWindow(const char* name) {
  const ImGuiIO& io = ImGui::GetIO();
  const auto L = defaultLayout(io.DisplaySize, menuBarHeight(), statusBarHeight());
  auto it = L.find(name);
  if (it == L.end()) return;
  // A tile never grows past the work area; at tiny sizes (400x300) the tiles shrink to what fits
  // and the minimum only keeps ImGui's own constraint sane.
  const ImVec2 mn = minimumPanelSize();
  const R::Rect r = it->second;
  const ImGuiCond cond = g_layout.reflow ? ImGuiCond_Always : ImGuiCond_FirstUseEver;
  ImGui::SetNextWindowPos(r.min(), cond);
  ImGui::SetNextWindowSize({r.w, r.h}, cond);
  ImGui::SetNextWindowSizeConstraints({std::min(mn.x, r.w), std::min(mn.y, r.h)},
                                      {std::max(1.0f, io.DisplaySize.x), std::max(1.0f, io.DisplaySize.y)});
}

bool layoutValid(const std::map<std::string, R::Rect>& rects, ImVec2 display, float menuH,
                 float statusH) {
  const float top = std::ceil(menuH), bottom = std::floor(display.y - statusH);
  for (const auto& [name, r] : rects) {
    if (r.x < -1 || r.y < top - 1 || r.x + r.w > display.x + 1 || r.y + r.h > bottom + 1)
      return false;
    if (!tiled(name)) continue;
    for (const auto& [other, q] : rects) {
      if (other <= name || !tiled(other)) continue;
      const float ox = std::min(r.x + r.w, q.x + q.w) - std::max(r.x, q.x);
      const float oy = std::min(r.y + r.h, q.y + q.h) - std::max(r.y, q.y);
      if (ox > 1 && oy > 1) return false;
    }
  }
  return true;
}

}  // namespace td::panels
