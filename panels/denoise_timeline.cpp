// Denoising timeline: a slider over the DDIM trace entries (up/down keys, space plays), the
// filmstrip of the steps, and the "did the denoiser do anything" plot: mean and max waypoint
// movement per step and the spread between samples per step.
#include <algorithm>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/plot.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"
#include "renderers/views/filmstrip_view.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class DenoiseTimeline : public Panel {
 public:
  const char* name() const override { return "Denoising timeline"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    const int n = s.numSteps();
    if (ImGui::Button(s.playing() ? "Pause" : "Play")) q.push(cmd::TogglePlay{});
    probe("play");
    ImGui::SameLine();
    int step = s.step();
    ImGui::SetNextItemWidth(-1);
    if (ImGui::SliderInt("##step", &step, 0, std::max(n, 1), "step %d")) q.push(cmd::SetStep{step});
    probe("step");
    const int m = s.firstPlanModel();
    if (m < 0) {
      ImGui::TextDisabled("no plan yet");
      return;
    }
    const auto& run = *s.plan(m)->run;
    const auto& tr = run.plan.trace;
    const float stripH = std::max(60.0f, ImGui::GetContentRegionAvail().y * 0.5f);
    Canvas strip = beginCanvas("filmstrip", stripH);
    R::FilmstripView f;
    f.trace = tr;
    f.target = s.scene() ? s.scene()->target : R::Trajectory{};
    f.chosen = run.plan.chosen;
    f.showX0 = s.view().showX0;
    f.title = f.showX0 ? "filmstrip: x_t, x0 pred dashed" : "filmstrip: x_t";
    const std::string runKey = run.name + "@" + keyOf(&run) + "|" + keyOf(ctx.style.fontScale) +
                               (f.showX0 ? "|x0" : "");
    // The filmstrip shows every step at once: one texture per plan.
    m_strip.draw(*strip.dl, strip.rect, runKey,
                 [&](ImDrawList& dl, const R::Rect& r) { R::drawFilmstrip(dl, r, f, ctx.style); });
    // Clicking a frame of the filmstrip jumps to its step.
    const auto frames = R::filmstripSteps(f);
    if (strip.clicked && !frames.empty()) {
      const float fw = strip.rect.w / float(frames.size());
      const int idx =
          std::clamp(int((strip.mouse.x - strip.rect.x) / fw), 0, int(frames.size()) - 1);
      q.push(cmd::SetStep{frames[size_t(idx)]});
    }
    Canvas plot = beginCanvas("plot");
    const StepStats st = stepStats(tr);
    std::vector<PlotSeries> series(3);
    series[0] = {"mean movement (m)", {}, IM_COL32(90, 200, 255, 255)};
    series[1] = {"max movement (m)", {}, IM_COL32(90, 120, 255, 200)};
    series[2] = {"sample spread (m)", {}, IM_COL32(255, 170, 60, 255)};
    for (size_t i = 0; i < st.meanMove.size(); ++i) {
      series[0].points.push_back({double(i + 1), st.meanMove[i]});
      series[1].points.push_back({double(i + 1), st.maxMove[i]});
    }
    for (size_t i = 0; i < st.spread.size(); ++i)
      series[2].points.push_back({double(i), st.spread[i]});
    if (!st.x0Move.empty()) {
      // Where the denoiser is heading: how much its prediction of the clean trajectory still moves.
      series.push_back({"x0 pred movement (m)", {}, IM_COL32(120, 230, 120, 255)});
      for (size_t i = 0; i < st.x0Move.size(); ++i)
        series.back().points.push_back({double(i + 1), st.x0Move[i]});
    }
    PlotOptions po;
    po.title = "did the denoiser do anything?";
    po.xLabel = "step";
    po.integerX = true;
    po.cursorX = s.step();
    po.yLabel[0] = "m";
    // Hovered, the plot follows the mouse (read-out): drawn straight; else one texture per step.
    if (plot.hovered)
      drawPlot(*plot.dl, plot.rect, series, po, ctx.style, plot.mouse);
    else
      m_plot.draw(*plot.dl, plot.rect, runKey + "|" + std::to_string(s.step()),
                  [&](ImDrawList& dl, const R::Rect& r) {
                    drawPlot(dl, r, series, po, ctx.style, ImVec2(-1e9f, -1e9f));
                  });
  }

 private:
  RenderCache m_strip{4}, m_plot;
};
}  // namespace

std::unique_ptr<Panel> makeDenoiseTimeline() {
  return std::make_unique<DenoiseTimeline>();
}

}  // namespace td::panels
