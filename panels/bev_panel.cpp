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

namespace {
class BevPanel : public Panel {
 public:
  const char* name() const override { return "BEV"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    const auto& view = s.view();
    const char* colorings[] = {"by sample", "by step", "by score"};
    int c = int(view.coloring);
    ImGui::SetNextItemWidth(100);
    if (ImGui::Combo("colour", &c, colorings, 3)) q.push(cmd::SetColoring{R::SampleColoring(c)});
    probe("colour");
    sameLineIfFits("annotations (eval only)");
    bool ann = view.annotations;
    if (ImGui::Checkbox("annotations (eval only)", &ann)) q.push(cmd::SetAnnotations{ann});
    probe("annotations");
    sameLineIfFits("x0 pred");
    bool x0 = view.showX0;
    if (ImGui::Checkbox("x0 pred", &x0)) q.push(cmd::SetShowX0{x0});
    probe("x0");
    sameLineIfFits("reset view");
    if (ImGui::SmallButton("reset view")) q.push(cmd::SetBevCamera{fig::kDefaultBevCamera});
    probe("reset");
    const int m = s.firstPlanModel();
    Canvas cv = beginCanvas("canvas");
    if (!s.scene() || m < 0) {
      const std::string wait = !s.sceneError().empty() ? s.sceneError() : s.waitingFor();
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText, wait, {0.5f, 0.5f});
      return;
    }
    fig::BevCamera cam = view.bev;
    if (bevNavigate(cv, cam)) q.push(cmd::SetBevCamera{cam});
    const auto& run = *s.plan(m)->run;
    const auto bev = sessionBev(s, run, s.step());
    m_cache.draw(
        *cv.dl, cv.rect, bevKey(s, run, s.step(), ctx),
        [&](ImDrawList& dl, const R::Rect& r) { R::drawBevContent(dl, r, bev, ctx.style); });
    if (view.showX0) fig::drawX0(*cv.dl, cv.rect, bev, run, s.step());
    const auto& layer = bev.layers.back();
    drawHighlight(*cv.dl, cv.rect, bev, layer, s.highlightedSample());
    // The legend, colour bar, scale bar and title over the overlays (as in an exported figure).
    R::drawBevLabels(*cv.dl, cv.rect, bev, ctx.style);
    if (cv.hovered) {
      const ImVec2 p = bevPoint(cv, view.bev);
      const int near = nearestSample(layer, p.x, p.y, 1.5f);
      std::string text = "x " + R::formatValue(p.x, 3) + " m  y " + R::formatValue(p.y, 3) + " m";
      if (near >= 0) text += "  sample " + std::to_string(near);
      // Top right, on a backing box: the scale bar and legend own the bottom and top-left.
      const ImVec2 sz = R::textSize(ctx.style, text);
      const ImVec2 at{cv.rect.x + cv.rect.w - sz.x - 10, cv.rect.y + cv.rect.h - sz.y - 30};
      cv.dl->AddRectFilled({at.x - 4, at.y - 2}, {at.x + sz.x + 4, at.y + sz.y + 2},
                           R::withAlpha(ctx.style.panel, 220));
      R::drawText(*cv.dl, ctx.style, at, ctx.style.text, text);
      if (cv.clicked) q.push(cmd::Highlight{near});
    }
  }

 private:
  RenderCache m_cache;
};
}  // namespace

std::unique_ptr<Panel> makeBevPanel() {
  return std::make_unique<BevPanel>();
}

}  // namespace td::panels
