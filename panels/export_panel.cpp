// Export panel: the current scene, step and checkpoints as a PNG through the same off-screen path
// as `trajdiff render` (renderers/figure), or saved as a recipe that `trajdiff render --recipe`
// redoes.
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "renderers/figure/figure.hpp"

namespace td::panels {

namespace {
class ExportPanel : public Panel {
 public:
  const char* name() const override { return "Export"; }
  void draw(const Session& s, Intents& in, PanelContext&) override {
    ImGui::SetNextWindowPos({400, 300}, ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize({420, 220}, ImGuiCond_FirstUseEver);
    if (!ImGui::Begin(name(), &open)) return ImGui::End();
    const auto& names = td::render::figure::kViewNames;
    if (m_views.size() != names.size()) {
      m_views.assign(names.size(), false);
      m_views[0] = true;
    }
    for (size_t i = 0; i < names.size(); ++i) {
      bool v = m_views[i];
      if (i) ImGui::SameLine();
      ImGui::Checkbox(names[i].c_str(), &v);
      probe("view-" + names[i]);
      m_views[i] = v;
    }
    ImGui::SetNextItemWidth(-1);
    ImGui::InputText("##out", m_out, sizeof(m_out));
    probe("path");
    std::vector<std::string> views;
    for (size_t i = 0; i < names.size(); ++i)
      if (m_views[i]) views.push_back(names[i]);
    const std::string out = m_out;
    if (ImGui::Button("Export PNG") && !out.empty()) {
      in.exportPng = out;
      in.exportViews = views;
    }
    probe("export");
    ImGui::SameLine();
    if (ImGui::Button("Save as recipe") && !out.empty()) {
      const auto dot = out.rfind('.');
      in.saveRecipe = (dot == std::string::npos ? out : out.substr(0, dot)) + ".json";
      in.exportViews = views;
    }
    probe("recipe");
    for (const auto& e : s.exported()) ImGui::TextDisabled("wrote %s", e.c_str());
    ImGui::End();
  }

 private:
  std::vector<bool> m_views;
  char m_out[512] = "figure.png";
};
}  // namespace

std::unique_ptr<Panel> makeExportPanel() {
  auto p = std::make_unique<ExportPanel>();
  p->open = false;
  return p;
}

}  // namespace td::panels
