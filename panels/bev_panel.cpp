// BEV panel: LiDAR underlay, K samples at the current denoising step, target, chosen plan,
// annotations on demand; hover shows ego-frame coordinates and the sample under the cursor; the
// mouse wheel zooms about the cursor, dragging pans (the camera is shared with compare/what-if).
#include <algorithm>
#include <cmath>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"

namespace td::panels {

namespace R = td::render;

// Zoom/pan of a BEV camera from one canvas's mouse input (shared by the BEV-like panels).
void bevNavigate(const Canvas& c, PanelContext& ctx) {
  if (!c.hovered && !c.active) return;
  const ImGuiIO& io = ImGui::GetIO();
  const auto t = R::bevTransform(c.rect, ctx.bevCentreX, ctx.bevCentreY, ctx.bevSpan);
  if (c.active && ImGui::IsMouseDragging(ImGuiMouseButton_Right, 0.0f)) {
    ctx.bevCentreX += io.MouseDelta.y / t.pixelsPerMetre;  // up on screen is +x
    ctx.bevCentreY += io.MouseDelta.x / t.pixelsPerMetre;  // left on screen is +y
  }
  if (c.hovered && io.MouseWheel != 0) {
    // Keep the point under the cursor fixed while the span changes.
    const float mx = ctx.bevCentreX - (c.mouse.y - t.centrePx.y) / t.pixelsPerMetre;
    const float my = ctx.bevCentreY - (c.mouse.x - t.centrePx.x) / t.pixelsPerMetre;
    const float f = std::pow(0.85f, io.MouseWheel);
    ctx.bevSpan = std::clamp(ctx.bevSpan * f, 4.0f, 400.0f);
    ctx.bevCentreX = mx - (mx - ctx.bevCentreX) * f;
    ctx.bevCentreY = my - (my - ctx.bevCentreY) * f;
  }
}

// Ego-frame coordinates of a pixel in a BEV canvas.
ImVec2 bevPoint(const Canvas& c, const PanelContext& ctx) {
  const auto t = R::bevTransform(c.rect, ctx.bevCentreX, ctx.bevCentreY, ctx.bevSpan);
  return {ctx.bevCentreX - (c.mouse.y - t.centrePx.y) / t.pixelsPerMetre,
          ctx.bevCentreY - (c.mouse.x - t.centrePx.x) / t.pixelsPerMetre};
}

namespace {
class BevPanel : public Panel {
 public:
  const char* name() const override { return "BEV"; }
  void draw(const Session& s, Intents& in, PanelContext& ctx) override {
    setDefaultWindow(name());
    if (!beginCanvasWindow(name(), &open)) return endCanvasWindow();
    const char* colorings[] = {"by sample", "by step", "by score"};
    int c = int(ctx.coloring);
    ImGui::SetNextItemWidth(100);
    if (ImGui::Combo("colour", &c, colorings, 3)) ctx.coloring = R::SampleColoring(c);
    probe("colour");
    ImGui::SameLine();
    ImGui::Checkbox("annotations (eval only)", &ctx.annotations);
    probe("annotations");
    ImGui::SameLine();
    if (ImGui::SmallButton("reset view")) ctx.bevCentreX = 12, ctx.bevCentreY = 0, ctx.bevSpan = 64;
    probe("reset");
    const int m = firstPlanModel(s);
    Canvas cv = beginCanvas("canvas");
    if (!s.scene() || m < 0) {
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText,
                  s.sceneError().empty() ? "planning ..." : s.sceneError(), {0.5f, 0.5f});
      return endCanvasWindow();
    }
    bevNavigate(cv, ctx);
    const auto* entry = s.plan(m);
    const auto bev = makeBevView(*s.scene(), *entry->run, s.step(), ctx, entry->scores.get());
    m_cache.draw(*cv.dl, cv.rect,
                 bevKey(*s.scene(), *entry->run, s.step(), ctx, entry->scores.get()),
                 [&](ImDrawList& dl, const R::Rect& r) { R::drawBev(dl, r, bev, ctx.style); });
    const auto& layer = bev.layers.back();
    drawHighlight(*cv.dl, cv.rect, bev, layer, s.highlightedSample());
    if (cv.hovered) {
      const ImVec2 p = bevPoint(cv, ctx);
      const int near = nearestSample(layer, p.x, p.y, 1.5f);
      std::string text = "x " + R::formatValue(p.x, 3) + " m  y " + R::formatValue(p.y, 3) + " m";
      if (near >= 0) text += "  sample " + std::to_string(near);
      R::drawText(*cv.dl, ctx.style, {cv.rect.x + 6, cv.rect.y + cv.rect.h - 20}, ctx.style.text,
                  text);
      if (cv.clicked) in.highlightSample = near;
    }
    endCanvasWindow();
  }

 private:
  RenderCache m_cache;
};
}  // namespace

std::unique_ptr<Panel> makeBevPanel() {
  return std::make_unique<BevPanel>();
}

}  // namespace td::panels
