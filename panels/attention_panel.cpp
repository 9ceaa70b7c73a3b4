// Attention panel: pick module, layer, head or mean, query and step of a captured attention map and
// overlay its weights on the BEV; or the rollout of a DiT waypoint query through the Q-former.
#include <algorithm>
#include <cmath>
#include <set>

#include "engine/core/error.hpp"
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
  void draw(const Session& s, Intents&, PanelContext& ctx) override {
    setDefaultWindow(name());
    if (!beginCanvasWindow(name(), &open)) return endCanvasWindow();
    const int m = firstPlanModel(s);
    if (m < 0 || !s.scene()) {
      ImGui::TextDisabled("no plan yet");
      return endCanvasWindow();
    }
    const auto& run = *s.plan(m)->run;
    const auto& maps = run.plan.attention;
    std::vector<std::string> modules;
    for (const auto& a : maps)
      if (std::find(modules.begin(), modules.end(), a.module) == modules.end())
        modules.push_back(a.module);
    if (modules.empty()) {
      ImGui::TextDisabled("this plan captured no attention");
      return endCanvasWindow();
    }
    m_module = std::min(m_module, int(modules.size()) - 1);
    ImGui::SetNextItemWidth(140);
    if (ImGui::BeginCombo("module", modules[size_t(m_module)].c_str())) {
      for (int i = 0; i < int(modules.size()); ++i)
        if (ImGui::Selectable(modules[size_t(i)].c_str(), i == m_module)) m_module = i;
      ImGui::EndCombo();
    }
    probe("module");
    const std::string& mod = modules[size_t(m_module)];
    int layers = 0, heads = 1, queries = 1;
    std::set<int> steps;
    for (const auto& a : maps)
      if (a.module == mod) {
        layers = std::max(layers, a.layer + 1);
        heads = std::max(heads, a.heads);
        queries = std::max(queries, a.queries);
        if (a.step >= 0) steps.insert(a.step);
      }
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("layer", &m_layer, 0, std::max(0, layers - 1));
    probe("layer");
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("head (-1 mean)", &m_head, -1, heads - 1);
    probe("head");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    ImGui::SliderInt("query", &m_query, 0, queries - 1);
    probe("query");
    ImGui::SameLine();
    ImGui::Checkbox("rollout", &m_rollout);
    probe("rollout");
    // The DiT maps exist per denoising step: follow the timeline's step (clamped to what exists).
    int step = -1;
    if (!steps.empty()) step = std::min(s.step(), *steps.rbegin());
    m_layer = std::clamp(m_layer, 0, std::max(0, layers - 1));
    m_head = std::clamp(m_head, -1, heads - 1);
    m_query = std::clamp(m_query, 0, queries - 1);
    Canvas cv = beginCanvas("canvas");
    R::AttentionView a;
    a.bev = makeBevView(*s.scene(), run, s.step(), ctx, nullptr);
    a.bev.title = "attention";
    a.gridRange = s.scene()->lidarRange;
    std::string error;
    try {
      if (m_rollout) {
        const auto* dit = R::findAttention(maps, "dit.cross", m_layer, step);
        const auto* qf = R::findAttention(maps, "qformer.cross", 0, -1);
        if (!dit || !qf) throw td::engine::Error("rollout needs dit.cross and qformer.cross maps");
        a.weights = R::attentionRollout(*dit, *qf, std::min(m_query, dit->queries - 1));
        a.label = "rollout dit.cross L" + std::to_string(m_layer) + " -> qformer.cross";
      } else {
        const auto* map = R::findAttention(maps, mod, m_layer, steps.empty() ? -1 : step);
        if (!map) throw td::engine::Error("no map for this module/layer/step");
        a.weights = R::attentionRow(*map, m_head, std::min(m_query, map->queries - 1));
        a.label = mod + " L" + std::to_string(m_layer) +
                  (map->step >= 0 ? " step " + std::to_string(map->step) : "") + " head " +
                  (m_head < 0 ? std::string("mean") : std::to_string(m_head)) + " query " +
                  std::to_string(m_query);
      }
      // A DiT memory is the BEV grid plus one ego token (see renderers/figure/figure.cpp).
      int side = int(std::lround(std::sqrt(double(a.weights.size()))));
      if (side * side != int(a.weights.size()) && !a.weights.empty()) {
        a.label += "  (ego token " + R::formatValue(a.weights.back(), 3) + ")";
        a.weights.pop_back();
        side = int(std::lround(std::sqrt(double(a.weights.size()))));
      }
      if (side * side != int(a.weights.size()))
        throw td::engine::Error("keys of " + mod + " are not a square BEV grid");
      a.gridSide = side;
      const std::string key = bevKey(*s.scene(), run, s.step(), ctx, nullptr) + "|" + a.label +
                              "|" + (m_rollout ? "r" : "-");
      m_cache.draw(*cv.dl, cv.rect, key, [&](ImDrawList& dl, const R::Rect& r) {
        R::drawAttention(dl, r, a, ctx.style);
      });
    } catch (const std::exception& e) {
      R::drawText(*cv.dl, ctx.style, cv.rect.centre(), ctx.style.dimText, e.what(), {0.5f, 0.5f});
    }
    endCanvasWindow();
  }

 private:
  int m_module = 0, m_layer = 0, m_head = -1, m_query = 0;
  bool m_rollout = false;
  RenderCache m_cache;
};
}  // namespace

std::unique_ptr<Panel> makeAttentionPanel() {
  return std::make_unique<AttentionPanel>();
}

}  // namespace td::panels
