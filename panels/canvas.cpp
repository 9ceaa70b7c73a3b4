// Custom-drawn panel areas (see canvas.hpp).
#include "panels/canvas.hpp"

#include <imgui_internal.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "panels/probe.hpp"
#include "renderers/imgui/draw_passes.hpp"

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

namespace {
struct PanelWindowState {
  bool split = false;  // between beginPanelWindow (not collapsed) and endPanelWindow
  std::vector<td::render::Rect> opaque;
};
PanelWindowState g_panelWindow;
}  // namespace

bool beginPanelWindow(const char* name, bool* open) {
  const bool shown = ImGui::Begin(name, open, ImGuiWindowFlags_NoBackground);
  g_panelWindow.opaque.clear();
  g_panelWindow.split = shown;
  // Widgets go to channel 1; the background pieces, known only at the end, to channel 0 below.
  if (shown) {
    ImGui::GetWindowDrawList()->ChannelsSplit(2);
    ImGui::GetWindowDrawList()->ChannelsSetCurrent(1);
  }
  return shown;
}

void markOpaque(const td::render::Rect& r) {
  if (g_panelWindow.split) g_panelWindow.opaque.push_back(r);
}

void endPanelWindow() {
  if (g_panelWindow.split) {
    g_panelWindow.split = false;
    ImGuiWindow* win = ImGui::GetCurrentWindow();
    ImDrawList* dl = win->DrawList;
    dl->ChannelsSetCurrent(0);
    // ImGui's own background rectangle (imgui.cpp RenderWindowDecorations), minus the opaque
    // canvases: split into horizontal bands at their edges, each band minus the canvases in it.
    // Around the resize grip, which Begin drew before this (the app's clear colour there is the
    // background's, see StudioApp::frame). ImGui draws no outer border on a NoBackground window:
    // drawn after the background, as RenderWindowOuterBorders does.
    const float x0 = win->Pos.x, x1 = win->Pos.x + win->Size.x;
    const float y0 = win->Pos.y + win->TitleBarHeight(), y1 = win->Pos.y + win->Size.y;
    const float grip = std::floor(std::max(
        ImGui::GetFontSize() * 1.35f, win->WindowRounding + 1.0f + ImGui::GetFontSize() * 0.2f));
    const ImU32 col = ImGui::GetColorU32(ImGuiCol_WindowBg);
    // The canvases clipped to the window (what the window's clip rect lets them paint).
    std::vector<td::render::Rect> holes;
    const ImVec4 clip =
        dl->_ClipRectStack.Size ? dl->_ClipRectStack.back() : ImVec4(x0, y0, x1, y1);
    for (const auto& r : g_panelWindow.opaque) {
      const float a = std::max({r.x, x0, clip.x}), b = std::min({r.x + r.w, x1, clip.z});
      const float c = std::max({r.y, y0, clip.y}), d = std::min({r.y + r.h, y1, clip.w});
      if (b > a && d > c) holes.push_back({a, c, b - a, d - c});
    }
    // ImGui paints its background under the window's outer clip, not the inner one widgets get.
    dl->PushClipRect(win->Pos, {x1, y1}, false);
    holes.push_back({x1 - grip, y1 - grip, grip, grip});
    td::render::imgui::beginClearColouredBackground(*dl);
    std::vector<float> ys = {y0, y1};
    for (const auto& h : holes) ys.push_back(h.y), ys.push_back(h.y + h.h);
    std::sort(ys.begin(), ys.end());
    ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
    for (size_t i = 0; i + 1 < ys.size(); ++i) {
      const float ya = ys[i], yb = ys[i + 1];
      if (ya < y0 || yb > y1 || yb <= ya) continue;
      std::vector<std::pair<float, float>> cut;
      for (const auto& h : holes)
        if (h.y <= ya && h.y + h.h >= yb) cut.emplace_back(h.x, h.x + h.w);
      std::sort(cut.begin(), cut.end());
      float x = x0;
      for (const auto& [a, b] : cut) {
        if (a > x) dl->AddRectFilled({x, ya}, {a, yb}, col);
        x = std::max(x, b);
      }
      if (x < x1) dl->AddRectFilled({x, ya}, {x1, yb}, col);
    }
    td::render::imgui::endClearColouredBackground(*dl);
    if (win->WindowBorderSize > 0)
      dl->AddRect(win->Pos, {x1, y1}, ImGui::GetColorU32(ImGuiCol_Border), win->WindowRounding, 0,
                  win->WindowBorderSize);
    dl->PopClipRect();
    dl->ChannelsMerge();
  }
  ImGui::End();
}

void sameLineIfFits(const char* label, bool first) {
  if (first) return;
  const ImGuiStyle& st = ImGui::GetStyle();
  const float w = ImGui::GetFrameHeight() + st.ItemInnerSpacing.x + ImGui::CalcTextSize(label, nullptr, true).x;
  const float right = ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x;
  ImGui::SameLine();
  if (ImGui::GetCursorScreenPos().x + w > right) ImGui::NewLine();
}

bool bevNavigate(const Canvas& c, td::render::figure::BevCamera& cam) {
  if (!c.hovered && !c.active) return false;
  const ImGuiIO& io = ImGui::GetIO();
  const auto t = td::render::bevTransform(c.rect, cam.centreX, cam.centreY, cam.span);
  const auto before = cam;
  if (c.active && ImGui::IsMouseDragging(ImGuiMouseButton_Right, 0.0f)) {
    cam.centreX += io.MouseDelta.y / t.pixelsPerMetre;  // up on screen is +x
    cam.centreY += io.MouseDelta.x / t.pixelsPerMetre;  // left on screen is +y
  }
  if (c.hovered && io.MouseWheel != 0) {
    // Keep the point under the cursor fixed while the span changes.
    const ImVec2 m = bevPoint(c, cam);
    const float f = std::pow(0.85f, io.MouseWheel);
    cam.span = std::clamp(cam.span * f, 4.0f, 400.0f);
    cam.centreX = m.x - (m.x - cam.centreX) * f;
    cam.centreY = m.y - (m.y - cam.centreY) * f;
  }
  return !(cam == before);
}

ImVec2 bevPoint(const Canvas& c, const td::render::figure::BevCamera& cam) {
  const auto t = td::render::bevTransform(c.rect, cam.centreX, cam.centreY, cam.span);
  return {cam.centreX - (c.mouse.y - t.centrePx.y) / t.pixelsPerMetre,
          cam.centreY - (c.mouse.x - t.centrePx.x) / t.pixelsPerMetre};
}

}  // namespace td::panels
