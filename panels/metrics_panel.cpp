// Metrics panel: PDMS and sub-scores of each of the K samples (PDM scorer), the chosen sample and
// the best-of-K oracle; clicking a row highlights that sample in every view.
#include <cstdio>
#include <string>

#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"

namespace td::panels {

namespace {
// A score with two decimals and no trailing zeros: 0.873 -> "0.87", 0.5 -> "0.5", 1 -> "1".
std::string compactScore(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  return s == "-0" ? "0" : s;
}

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
      if (chosen < int(sc->samples.size()) && sc->best >= 0) {
        char a[64], b[64];
        std::snprintf(a, sizeof a, "chosen #%d PDMS %.3f", chosen,
                      sc->samples[size_t(chosen)].score);
        std::snprintf(b, sizeof b, "oracle #%d PDMS %.3f", sc->best,
                      sc->samples[size_t(sc->best)].score);
        // One line when it fits the panel, else two (never clipped).
        const float gap = ImGui::CalcTextSize("   ").x;
        if (ImGui::CalcTextSize(a).x + gap + ImGui::CalcTextSize(b).x <=
            ImGui::GetContentRegionAvail().x)
          ImGui::Text("%s   %s", a, b);
        else
          ImGui::Text("%s\n%s", a, b);
      }
      ImGui::TextDisabled("* chosen   ^ best-of-K oracle");
      const std::string table = "samples##" + std::to_string(m);
      if (ImGui::BeginTable(table.c_str(), 8,
                            ImGuiTableFlags_RowBg | ImGuiTableFlags_Borders |
                                ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_NoHostExtendX)) {
        // Row labels stay short ("3 *", "0 ^": the line above says what the marks mean) and each
        // column is as wide as its widest cell ("0.87", "0.5", "1": the sub-scores NC, DAC, DDC,
        // TTC and C take 0, 0.5 or 1), so a narrow panel (1280x720) clips neither.
        ImGui::TableSetupColumn("#", ImGuiTableColumnFlags_WidthFixed,
                                ImGui::CalcTextSize("31 *^").x);
        for (const char* h : {"PDMS", "NC", "DAC", "DDC", "TTC", "EP", "C"})
          ImGui::TableSetupColumn(h, ImGuiTableColumnFlags_WidthFixed);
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
            ImGui::TextUnformatted(compactScore(v).c_str());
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
