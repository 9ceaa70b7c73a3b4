// Metrics panel: PDMS and sub-scores of each of the K samples (PDM scorer), the chosen sample and
// the best-of-K oracle; clicking a row highlights that sample in every view.
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"

namespace td::panels {

namespace {
class MetricsPanel : public Panel {
 public:
  const char* name() const override { return "Metrics"; }
  void draw(const Session& s, Intents& in, PanelContext&) override {
    setDefaultWindow(name());
    if (!ImGui::Begin(name(), &open)) return ImGui::End();
    for (int m = 0; m < int(s.models().size()); ++m) {
      const auto* p = s.plan(m);
      if (!p || !p->run) continue;
      const auto& sc = p->scores;
      ImGui::Text("%s", s.models()[size_t(m)].name.c_str());
      if (!sc || !sc->error.empty()) {
        ImGui::TextDisabled("not scored: %s", sc ? sc->error.c_str() : "-");
        continue;
      }
      const int chosen = p->run->plan.chosen;
      if (chosen < int(sc->samples.size()) && sc->best >= 0)
        ImGui::Text("chosen #%d PDMS %.3f   oracle #%d PDMS %.3f", chosen,
                    sc->samples[size_t(chosen)].score, sc->best,
                    sc->samples[size_t(sc->best)].score);
      const std::string table = "samples##" + std::to_string(m);
      if (ImGui::BeginTable(table.c_str(), 8, ImGuiTableFlags_RowBg | ImGuiTableFlags_Borders)) {
        for (const char* h : {"#", "PDMS", "NC", "DAC", "DDC", "TTC", "EP", "C"})
          ImGui::TableSetupColumn(h);
        ImGui::TableHeadersRow();
        for (int i = 0; i < int(sc->samples.size()); ++i) {
          const auto& r = sc->samples[size_t(i)];
          ImGui::TableNextRow();
          ImGui::TableNextColumn();
          std::string label = std::to_string(i);
          if (i == chosen) label += " chosen";
          if (i == sc->best) label += " oracle";
          label += "##m" + std::to_string(m) + "s" + std::to_string(i);
          if (ImGui::Selectable(label.c_str(), i == s.highlightedSample(),
                                ImGuiSelectableFlags_SpanAllColumns))
            in.highlightSample = i == s.highlightedSample() ? -1 : i;
          probe("sample" + std::to_string(i) + (m ? "@" + std::to_string(m) : ""));
          for (double v : {r.score, r.nc, r.dac, r.ddc, r.ttc, r.ep, r.comfort}) {
            ImGui::TableNextColumn();
            ImGui::Text("%.2f", v);
          }
        }
        ImGui::EndTable();
      }
    }
    ImGui::End();
  }
};
}  // namespace

std::unique_ptr<Panel> makeMetricsPanel() {
  return std::make_unique<MetricsPanel>();
}

}  // namespace td::panels
