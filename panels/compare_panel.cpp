// Compare panel: two or more checkpoints on the same scene, step and seed, side by side with a
// linked zoom/pan (one BEV camera) or overlaid in one BEV; chosen-plan PDMS per checkpoint here and
// the per-scene delta from the background eval.
#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class ComparePanel : public Panel {
 public:
  const char* name() const override { return "Compare"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    std::vector<int> ready;
    for (int m = 0; m < int(s.models().size()); ++m)
      if (s.plan(m) && s.plan(m)->run) ready.push_back(m);
    if (s.models().size() < 2) {
      ImGui::TextWrapped("Load two or more checkpoints (--ckpt A --ckpt B) to compare them.");
      return;
    }
    ImGui::Checkbox("overlay in one BEV", &m_overlay);
    probe("overlay");
    if (const auto* row = s.currentRow()) {
      for (int m = 0; m < int(s.models().size()); ++m) {
        ImGui::SameLine();
        const auto* p = s.plan(m);
        const bool scored = p && p->scores && p->run && p->scores->error.empty() &&
                            p->run->plan.chosen < int(p->scores->samples.size());
        if (scored)
          ImGui::Text("| %s PDMS %.3f", s.models()[size_t(m)].name.c_str(),
                      p->scores->samples[size_t(p->run->plan.chosen)].score);
        else
          ImGui::Text("| %s -", s.models()[size_t(m)].name.c_str());
      }
      if (row->evals.size() >= 2 && row->evals[0].done && row->evals[1].done &&
          row->evals[0].error.empty() && row->evals[1].error.empty()) {
        ImGui::SameLine();
        ImGui::Text("| eval delta B-A %+.3f",
                    row->evals[1].scores.score - row->evals[0].scores.score);
      }
    }
    if (ready.empty() || !s.scene()) return;
    Canvas cv = beginCanvas("canvas");
    const auto& cam = s.view().bev;
    if (fig::BevCamera c = cam; bevNavigate(cv, c)) q.push(cmd::SetBevCamera{c});
    if (m_overlay) {
      auto base = sessionBev(s, *s.plan(ready[0])->run, s.step());
      base.layers.clear();
      base.chosen = -1;
      base.title = "overlay: one colour per checkpoint";
      // The scene layer only (no samples): one texture per scene and camera.
      m_cache.draw(*cv.dl, cv.rect,
                   "overlay|" + bevKey(s, *s.plan(ready[0])->run, 0, ctx),
                   [&](ImDrawList& dl, const R::Rect& r) { R::drawBev(dl, r, base, ctx.style); });
      const auto t = R::bevTransform(cv.rect, cam.centreX, cam.centreY, cam.span);
      std::vector<R::LegendEntry> legend;
      cv.dl->PushClipRect(cv.rect.min(), cv.rect.max(), true);
      for (size_t i = 0; i < ready.size(); ++i) {
        const auto& run = *s.plan(ready[i])->run;
        const ImU32 col = R::categoricalColor(int(i) * 3 + 1);
        for (const auto& tr : layerAt(run.plan, s.step()).samples)
          R::drawTrajectory(*cv.dl, t, tr, R::withAlpha(col, 140), 1.5f, true, false);
        if (s.step() >= run.plan.trace.numSteps)
          R::drawTrajectory(*cv.dl, t, planTrajectory(run.plan, run.plan.chosen), col, 3.5f, true,
                            true);
        legend.push_back({col, run.name});
      }
      cv.dl->PopClipRect();
      R::drawLegend(*cv.dl, ctx.style, cv.rect.inset(30), legend);
    } else {
      const float w = cv.rect.w / float(ready.size());
      for (size_t i = 0; i < ready.size(); ++i) {
        const R::Rect r{cv.rect.x + w * float(i), cv.rect.y, w - 4, cv.rect.h};
        const auto* p = s.plan(ready[i]);
        m_cache.draw(*cv.dl, r, bevKey(s, *p->run, s.step(), ctx),
                     [&](ImDrawList& dl, const R::Rect& box) {
                       R::drawBev(dl, box, sessionBev(s, *p->run, s.step()), ctx.style);
                     });
      }
    }
  }

 private:
  bool m_overlay = false;
  RenderCache m_cache{48};  // side by side: one texture per checkpoint and step
};
}  // namespace

std::unique_ptr<Panel> makeComparePanel() {
  auto p = std::make_unique<ComparePanel>();
  p->open = false;
  return p;
}

}  // namespace td::panels
