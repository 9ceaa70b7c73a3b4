// Training curves: the series of one or more runs' JSONL logs (loss terms, lr, validation loss and
// PDMS), picked by name; losses on the left axis (linear or log), scores (PDMS, in [0, 1]) on the
// right one.
#include <set>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/plot.hpp"
#include "panels/probe.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
// Scores (PDMS and its sub-scores) live in [0, 1]: their own axis, never a log one.
bool isScore(const std::string& name) {
  return name.find("pdms") != std::string::npos || name.find("score") != std::string::npos;
}

class TrainingCurves : public Panel {
 public:
  const char* name() const override { return "Training curves"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    ImGui::SetNextItemWidth(300);
    ImGui::InputTextWithHint("##path", "RUN dir or train.jsonl", m_path, sizeof(m_path));
    probe("path");
    ImGui::SameLine();
    if (ImGui::Button("Add run") && m_path[0]) q.push(cmd::LoadRun{m_path});
    probe("add");
    ImGui::SameLine();
    ImGui::Checkbox("log y", &m_logY);
    std::set<std::string> names;
    for (const auto& r : s.trainingRuns())
      for (const auto& [n, pts] : r.series) names.insert(n);
    if (names.empty()) {
      ImGui::TextDisabled("no runs loaded (--run DIR)");
      return;
    }
    for (const auto& n : names) {
      bool on = m_shown.count(n) ? m_shown[n] : (n == "loss" || n == "val_loss" || n == "val_pdms");
      sameLineIfFits(n.c_str());
      if (ImGui::Checkbox(n.c_str(), &on)) m_shown[n] = on;
      m_shown[n] = on;
    }
    std::vector<PlotSeries> series;
    int c = 0;
    for (const auto& r : s.trainingRuns())
      for (const auto& [n, pts] : r.series)
        if (m_shown[n])
          series.push_back({n + "  " + r.path, pts, R::categoricalColor(c++), isScore(n) ? 1 : 0});
    Canvas cv = beginCanvas("plot");
    PlotOptions po;
    po.title = "training";
    po.xLabel = "step";
    po.logY = m_logY;
    po.yLabel[0] = "loss";
    po.yLabel[1] = "score";
    drawPlot(*cv.dl, cv.rect, series, po, ctx.style, cv.mouse);
  }

 private:
  char m_path[512] = "";
  bool m_logY = true;
  std::map<std::string, bool> m_shown;
};
}  // namespace

std::unique_ptr<Panel> makeTrainingCurves() {
  auto p = std::make_unique<TrainingCurves>();
  p->open = false;
  return p;
}

}  // namespace td::panels
