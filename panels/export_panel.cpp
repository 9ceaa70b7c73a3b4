// Export panel: the current scene, step and checkpoints as a PNG, or its denoising steps as an MP4,
// through the same off-screen path as `trajdiff render` (renderers/figure) on the app's export
// thread (the UI keeps running; progress and cancel here), or saved as a recipe that
// `trajdiff render --recipe` redoes.
#include <algorithm>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "renderers/figure/figure.hpp"

namespace td::panels {

namespace {
// `path` with its extension replaced by `ext` (".mp4", ".json").
std::string withExtension(const std::string& path, const std::string& ext) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.rfind('.');
  const bool hasExt = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  return (hasExt ? path.substr(0, dot) : path) + ext;
}

class ExportPanel : public Panel {
 public:
  const char* name() const override { return "Export"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext&) override {
    const auto& names = td::render::figure::kViewNames;
    if (m_views.size() != names.size()) {
      m_views.assign(names.size(), false);
      m_views[0] = true;
    }
    for (size_t i = 0; i < names.size(); ++i) {
      bool v = m_views[i];
      sameLineIfFits(names[i].c_str(), i == 0);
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
      q.push(cmd::Export{{studio::ExportRequest::Kind::kPng, withExtension(out, ".png"), views, 0}});
    }
    probe("export");
    ImGui::SameLine();
    if (ImGui::Button("Export MP4") && !out.empty()) {
      q.push(cmd::Export{
          {studio::ExportRequest::Kind::kVideo, withExtension(out, ".mp4"), views, double(m_fps)}});
    }
    probe("export-mp4");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(60);
    ImGui::InputInt("fps", &m_fps, 0);
    m_fps = std::clamp(m_fps, 1, 60);
    probe("fps");
    ImGui::SameLine();
    if (ImGui::Button("Save as recipe") && !out.empty()) {
      q.push(cmd::Export{
          {studio::ExportRequest::Kind::kRecipe, withExtension(out, ".json"), views, 0}});
    }
    probe("recipe");
    const auto& st = s.exportStatus();
    if (st.running) {
      const float f = st.total > 0 ? float(st.done) / float(st.total) : 0.0f;
      ImGui::ProgressBar(f, ImVec2(160, 0));
      ImGui::SameLine();
      ImGui::Text("%s  %d/%d%s", st.path.c_str(), st.done, st.total,
                  st.queued ? ("  (+" + std::to_string(st.queued) + " queued)").c_str() : "");
      ImGui::SameLine();
      if (ImGui::SmallButton("Cancel")) q.push(cmd::CancelExport{});
      probe("cancel");
    } else if (!st.lastError.empty()) {
      ImGui::TextDisabled("last export: %s", st.lastError.c_str());
    }
    for (const auto& e : s.exported()) ImGui::TextDisabled("wrote %s", e.c_str());
  }

 private:
  std::vector<bool> m_views;
  char m_out[512] = "figure.png";
  int m_fps = 4;
};
}  // namespace

std::unique_ptr<Panel> makeExportPanel() {
  auto p = std::make_unique<ExportPanel>();
  p->open = false;
  return p;
}

}  // namespace td::panels
