// Attention panel: pick module, layer, head or mean, query and step of a captured attention map and
// overlay its weights on the BEV; or the rollout of a DiT waypoint query through the Q-former.
#include <algorithm>
#include <cmath>
#include <set>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"
#include "renderers/views/attention_view.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class AttentionPanel : public Panel {
 public:
  const char* name() const override { return "Attention"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    const int m = s.firstPlanModel();
    if (m < 0 || !s.scene()) {
      ImGui::TextDisabled("no plan yet");
      return;
    }
    const auto& run = *s.plan(m)->run;
    const auto& maps = run.plan.attention;
    std::vector<std::string> modules;
    for (const auto& a : maps)
      if (std::find(modules.begin(), modules.end(), a.module) == modules.end())
        modules.push_back(a.module);
    if (modules.empty()) {
      ImGui::TextDisabled("this plan captured no attention");
      return;
    }
    // The selection lives in the session's view settings (exports and recipes show the same map).
    fig::AttentionSelection sel = s.view().attention;
    if (std::find(modules.begin(), modules.end(), sel.module) == modules.end()) sel.module = modules[0];
    const fig::AttentionSelection before = sel;
    ImGui::SetNextItemWidth(140);
    if (ImGui::BeginCombo("module", sel.module.c_str())) {
      for (const auto& mod : modules)
        if (ImGui::Selectable(mod.c_str(), mod == sel.module)) sel.module = mod;
      ImGui::EndCombo();
    }
    probe("module");
    int layers = 0, heads = 1, queries = 1;
    for (const auto& a : maps)
      if (a.module == sel.module) {
        layers = std::max(layers, a.layer + 1);
        heads = std::max(heads, a.heads);
        queries = std::max(queries, a.queries);
      }
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("layer", &sel.layer, 0, std::max(0, layers - 1));
    probe("layer");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("head", &sel.head, -1, heads - 1, sel.head < 0 ? "mean" : "%d");
    probe("head");
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("query", &sel.query, 0, queries - 1);
    probe("query");
    ImGui::SameLine();
    ImGui::Checkbox("rollout", &sel.rollout);
    probe("rollout");
    sel.layer = std::clamp(sel.layer, 0, std::max(0, layers - 1));
    sel.head = std::clamp(sel.head, -1, heads - 1);
    sel.query = std::clamp(sel.query, 0, queries - 1);
    if (!(sel == before)) q.push(cmd::SetAttention{sel});
    // Per-step maps (the DiT's) follow the timeline's step, clamped to what was captured.
    sel = fig::attentionAtStep(sel, run, s.step());
    Canvas cv = beginCanvas("canvas");
    try {
      const auto a = fig::attentionOf(*s.scene(), run, sel, sessionBev(s, run, s.step()));
      const std::string key = bevKey(s, run, s.step(), ctx) + "|" + a.label;
      m_cache.draw(*cv.dl, cv.rect, key, [&](ImDrawList& dl, const R::Rect& r) {
        R::drawAttention(dl, r, a, ctx.style);
      });
    } catch (const std::exception& e) {
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText, e.what(), {0.5f, 0.5f});
    }
  }

 private:
  RenderCache m_cache;
};
}  // namespace
std::unique_ptr<Panel> makeAttentionPanel() {
  return std::make_unique<AttentionPanel>();
}

}  // namespace td::panels
