// Scene browser: every scene of a split with scenario type and, per checkpoint, the chosen plan's
// PDMS and failed sub-scores; search, filter by type or failure, sort by score or by the score
// difference of two checkpoints ("regressions first"); the background eval and its progress.
#include <algorithm>
#include <cmath>
#include <set>

#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "panels/scene_order.hpp"

namespace td::panels {

namespace {
class SceneBrowser : public Panel {
 public:
  const char* name() const override { return "Scene browser"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext&) override {
    const auto& rows = s.scenes();
    if (rows.empty()) {
      // Loading, or why not (a dataset that failed to open says so in the error banner).
      const std::string wait = s.waitingFor();
      ImGui::TextWrapped("%s", wait.empty() ? "No scenes (see the error above)." : wait.c_str());
      return;
    }
    const char* splits[] = {"all", "train", "val", "test"};
    ImGui::SetNextItemWidth(70);
    ImGui::Combo("split", &m_filter.split, splits, 4);
    probe("split");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    // The long hint only where it fits the field (a narrow browser at 1280x720 would clip it).
    const char* hint = "search token / log / type";
    if (ImGui::CalcTextSize(hint).x + 2 * ImGui::GetStyle().FramePadding.x >
        ImGui::GetContentRegionAvail().x)
      hint = "search";
    ImGui::InputTextWithHint("##search", hint, m_search, sizeof(m_search));
    probe("search");
    m_filter.search = m_search;
    std::set<std::string> typeSet;
    for (const auto& r : rows) typeSet.insert(r.scenario);
    std::vector<std::string> types{"all types"};
    types.insert(types.end(), typeSet.begin(), typeSet.end());
    m_typeIndex = std::min(m_typeIndex, int(types.size()) - 1);
    // Scenario type and failure filter share the row half and half, so neither is clipped.
    const float half =
        std::floor(0.5f * (ImGui::GetContentRegionAvail().x - ImGui::GetStyle().ItemSpacing.x));
    ImGui::SetNextItemWidth(half);
    if (ImGui::BeginCombo("##type", types[size_t(m_typeIndex)].c_str())) {
      for (int i = 0; i < int(types.size()); ++i)
        if (ImGui::Selectable(types[size_t(i)].c_str(), i == m_typeIndex)) m_typeIndex = i;
      ImGui::EndCombo();
    }
    probe("type");
    m_filter.scenario = m_typeIndex == 0 ? "" : types[size_t(m_typeIndex)];
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    ImGui::Combo("##failure", &m_filter.failure, kFailureNames, kNumFailures);
    probe("failure");
    const char* sorts[] = {"dataset order", "score (A) ascending", "B - A (regressions first)"};
    ImGui::SetNextItemWidth(-1);
    ImGui::Combo("##sort", &m_filter.sort, sorts, s.models().size() >= 2 ? 3 : 2);
    probe("sort");

    const auto order = sceneOrder(s.scenes(), m_filter);
    if (order != s.visibleOrder()) q.push(cmd::SetVisibleOrder{order});

    const int evalDone = s.evalDone(), evalTotal = s.evalTotal();
    if (evalTotal > 0 && evalDone < evalTotal) {
      ImGui::ProgressBar(float(evalDone) / float(evalTotal), ImVec2(-60, 0),
                         (std::to_string(evalDone) + "/" + std::to_string(evalTotal)).c_str());
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) q.push(cmd::CancelEval{});
      probe("cancel-eval");
    } else {
      if (ImGui::Button("Evaluate all scenes")) q.push(cmd::StartEval{});
      probe("evaluate");
      if (evalTotal > 0) {
        ImGui::SameLine();
        ImGui::TextDisabled("%d scored", evalDone);
      }
    }
    const int nm = int(s.models().size());
    const int cols = 2 + nm;
    if (ImGui::BeginTable("scenes", cols,
                          ImGuiTableFlags_ScrollY | ImGuiTableFlags_RowBg |
                              ImGuiTableFlags_Borders | ImGuiTableFlags_Resizable)) {
      ImGui::TableSetupScrollFreeze(0, 1);
      ImGui::TableSetupColumn("token");
      ImGui::TableSetupColumn("type");
      // A model's column is headed by what it shows (PDMS, numbered when there are several): a
      // checkpoint name ("tiny/step 717", "random-init:tiny") is cut at 1280x720. The name is
      // the header's tooltip.
      for (int m = 0; m < nm; ++m) ImGui::TableSetupColumn(scoreColumnLabel(m, nm).c_str());
      ImGui::TableNextRow(ImGuiTableRowFlags_Headers);
      for (int c = 0; c < cols; ++c) {
        if (!ImGui::TableSetColumnIndex(c)) continue;
        ImGui::TableHeader(ImGui::TableGetColumnName(c));
        if (c >= 2 && ImGui::IsItemHovered())
          ImGui::SetTooltip("PDMS of %s", s.models()[size_t(c - 2)].name.c_str());
      }
      ImGuiListClipper clip;
      clip.Begin(int(order.size()));
      while (clip.Step())
        for (int v = clip.DisplayStart; v < clip.DisplayEnd; ++v) {
          const int i = order[size_t(v)];
          const auto& r = rows[size_t(i)];
          ImGui::TableNextRow();
          ImGui::TableNextColumn();
          const std::string label = r.token.substr(0, 10) + "##scene" + std::to_string(i);
          if (ImGui::Selectable(label.c_str(), i == s.sceneIndex(),
                                ImGuiSelectableFlags_SpanAllColumns))
            q.push(cmd::SelectScene{i});
          probe("scene" + std::to_string(i));
          if (i == s.sceneIndex() && m_lastScene != i) ImGui::SetScrollHereY(0.5f);
          ImGui::TableNextColumn();
          ImGui::TextUnformatted(r.scenario.c_str());
          for (int m = 0; m < nm; ++m) {
            ImGui::TableNextColumn();
            const auto* e = m < int(r.evals.size()) ? &r.evals[size_t(m)] : nullptr;
            if (!e || !e->done) {
              ImGui::TextDisabled("-");
            } else if (!e->error.empty()) {
              ImGui::TextColored({1, 0.4f, 0.3f, 1}, "err");
              if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", e->error.c_str());
            } else {
              const std::string fails = failedSubScores(e->scores);
              ImGui::TextColored(
                  fails.empty() ? ImVec4(0.8f, 0.9f, 0.8f, 1) : ImVec4(1, 0.6f, 0.3f, 1), "%.3f %s",
                  e->scores.score, fails.c_str());
            }
          }
        }
      ImGui::EndTable();
    }
    m_lastScene = s.sceneIndex();
  }

 private:
  SceneFilter m_filter;
  char m_search[128] = "";
  int m_typeIndex = 0, m_lastScene = -1;
};
}  // namespace

std::unique_ptr<Panel> makeSceneBrowser() {
  return std::make_unique<SceneBrowser>();
}

}  // namespace td::panels
