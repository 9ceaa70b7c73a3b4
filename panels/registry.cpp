// The panel registry: every panel of the studio, in menu order; and the base's window handling.
#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"

namespace td::panels {

void Panel::draw(const Session& s, CommandQueue& q, const PanelContext& ctx) {
  if (!open) return;
  placeWindow(name());
  if (beginPanelWindow(name(), &open)) drawContent(s, q, ctx);
  endPanelWindow();
}

std::unique_ptr<Panel> makeSceneBrowser();
std::unique_ptr<Panel> makeBevPanel();
std::unique_ptr<Panel> makeCameraPanel();
std::unique_ptr<Panel> makeHeatmapPanel();
std::unique_ptr<Panel> makeAttentionPanel();
std::unique_ptr<Panel> makeDenoiseTimeline();
std::unique_ptr<Panel> makeMetricsPanel();
std::unique_ptr<Panel> makeComparePanel();
std::unique_ptr<Panel> makeWhatIfPanel();
std::unique_ptr<Panel> makeTrainingCurves();
std::unique_ptr<Panel> makeExportPanel();

std::vector<std::unique_ptr<Panel>> makePanels() {
  std::vector<std::unique_ptr<Panel>> p;
  p.push_back(makeSceneBrowser());
  p.push_back(makeBevPanel());
  p.push_back(makeCameraPanel());
  p.push_back(makeHeatmapPanel());
  p.push_back(makeAttentionPanel());
  p.push_back(makeDenoiseTimeline());
  p.push_back(makeMetricsPanel());
  p.push_back(makeComparePanel());
  p.push_back(makeWhatIfPanel());
  p.push_back(makeTrainingCurves());
  p.push_back(makeExportPanel());
  return p;
}

}  // namespace td::panels
