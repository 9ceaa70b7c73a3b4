// Cameras panel: the stitched front cameras with the target, the chosen plan and all K samples of
// the current denoising step projected in (clipped at the near plane and the image border).
#include "panels/canvas.hpp"
#include "panels/panel.hpp"
#include "panels/view_models.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class CameraPanel : public Panel {
 public:
  const char* name() const override { return "Cameras"; }
  void draw(const Session& s, Intents&, PanelContext& ctx) override {
    ImGui::SetNextWindowPos({850, 20}, ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize({750, 260}, ImGuiCond_FirstUseEver);
    if (!ImGui::Begin(name(), &open)) return ImGui::End();
    Canvas cv = beginCanvas("canvas");
    const int m = firstPlanModel(s);
    if (!s.scene() || m < 0) {
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText, "no plan yet",
                  {0.5f, 0.5f});
      return ImGui::End();
    }
    R::drawCameras(*cv.dl, cv.rect,
                   makeCameraView(*s.scene(), *s.plan(m)->run, s.step(), ctx,
                                  s.highlightedSample()),
                   ctx.style);
    ImGui::End();
  }
};
}  // namespace

std::unique_ptr<Panel> makeCameraPanel() {
  return std::make_unique<CameraPanel>();
}

}  // namespace td::panels
