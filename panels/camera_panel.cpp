// Cameras panel: the stitched front cameras with the target, the chosen plan and all K samples of
// the current denoising step projected in (clipped at the near plane and the image border).
#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class CameraPanel : public Panel {
 public:
  const char* name() const override { return "Cameras"; }
  void drawContent(const Session& s, CommandQueue&, const PanelContext& ctx) override {
    Canvas cv = beginCanvas("canvas");
    const int m = s.firstPlanModel();
    if (!s.scene() || m < 0) {
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText, "no plan yet",
                  {0.5f, 0.5f});
      return;
    }
    const auto& run = *s.plan(m)->run;
    const std::string key = s.scene()->token + "@" + keyOf(s.scene().get()) + "|" + run.name + "@" +
                            keyOf(&run) + "|" + std::to_string(s.step()) + "|" +
                            std::to_string(s.highlightedSample()) + (s.view().showX0 ? "|x0" : "") + "|" + keyOf(ctx.cameraTexture) +
                            "|" + keyOf(ctx.style.fontScale);
    m_cache.draw(*cv.dl, cv.rect, key, [&](ImDrawList& dl, const R::Rect& r) {
      R::drawCameras(dl, r, fig::camerasOf(*s.scene(), run, s.step(), ctx.cameraTexture, ctx.style,
                                     s.highlightedSample(), s.view().showX0),
                     ctx.style);
    });
  }

 private:
  RenderCache m_cache;
};
}  // namespace

std::unique_ptr<Panel> makeCameraPanel() {
  return std::make_unique<CameraPanel>();
}

}  // namespace td::panels
