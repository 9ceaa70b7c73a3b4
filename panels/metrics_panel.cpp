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
  void drawContent(const Session& s, CommandQueue& q, const PanelContext&) override {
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
      ImGui::TextDisabled("* chosen   ^ best-of-K oracle");
      const std::string table = "samples##" + std::to_string(m);
      if (ImGui::BeginTable(table.c_str(), 8,
                            ImGuiTableFlags_RowBg | ImGuiTableFlags_Borders |
                                ImGuiTableFlags_SizingStretchSame)) {
        // Row labels stay short ("3 *", "0 ^": the line above says what the marks mean), so a
        // narrow panel clips neither them nor the sub-scores.
        ImGui::TableSetupColumn("#", ImGuiTableColumnFlags_WidthFixed,
                                ImGui::CalcTextSize("31 *^").x);
        for (const char* h : {"PDMS", "NC", "DAC", "DDC", "TTC", "EP", "C"})
          ImGui::TableSetupColumn(h, ImGuiTableColumnFlags_WidthStretch);
        ImGui::TableHeadersRow();
        for (int i = 0; i < int(sc->samples.size()); ++i) {
          const auto& r = sc->samples[size_t(i)];
          ImGui::TableNextRow();
          ImGui::TableNextColumn();
          std::string label = std::to_string(i);
          if (i == chosen || i == sc->best) label += " ";
          if (i == chosen) label += "*";
          if (i == sc->best) label += "^";
          label += "##m" + std::to_string(m) + "s" + std::to_string(i);
          if (ImGui::Selectable(label.c_str(), i == s.highlightedSample(),
                                ImGuiSelectableFlags_SpanAllColumns))
            q.push(cmd::Highlight{i == s.highlightedSample() ? -1 : i});
          probe("sample" + std::to_string(i) + (m ? "@" + std::to_string(m) : ""));
          for (double v : {r.score, r.nc, r.dac, r.ddc, r.ttc, r.ep, r.comfort}) {
            ImGui::TableNextColumn();
            ImGui::Text("%.2f", v);
          }
        }
        ImGui::EndTable();
      }
    }
  }
};
}  // namespace

std::unique_ptr<Panel> makeMetricsPanel() {
  return std::make_unique<MetricsPanel>();
}

}  // namespace td::panels
