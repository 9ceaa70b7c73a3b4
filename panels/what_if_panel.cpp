// What-if panel: change the driving command, ego speed, seed, K, number of steps, eta or the
// sampling temperature and replan the current scene (or, with "apply to all scenes", every scene and
// "Evaluate all"); "Reset to logged" returns to the log's inputs; drag a waypoint of the highlighted
// sample at the current step and resume denoising from there (PlanRequest.initialXt / startStep).
#include <algorithm>
#include <cmath>

#include "panels/canvas.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/view_models.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
class WhatIfPanel : public Panel {
 public:
  const char* name() const override { return "What if"; }
  void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) override {
    // The form shows the current scene's parameters until the user edits it (then the edit stays
    // until Replan or Reset); a new scene starts from its own parameters.
    const std::string token = s.currentRow() ? s.currentRow()->token : "";
    if (token != m_token) m_token = token, m_dirty = false;
    if (!m_dirty) m_edit = s.params();
    const char* commands[] = {"logged", "left", "forward", "right", "unknown"};
    int cmd = m_edit.command + 1;
    ImGui::SetNextItemWidth(120);
    if (ImGui::Combo("command", &cmd, commands, 5)) m_edit.command = cmd - 1, m_dirty = true;
    probe("command");
    bool speedOverride = m_edit.speed >= 0;
    ImGui::SameLine();
    if (ImGui::Checkbox("speed", &speedOverride)) {
      m_edit.speed = speedOverride ? 5.0 : -1.0;
      m_dirty = true;
    }
    probe("speed-override");
    if (speedOverride) {
      float v = float(m_edit.speed);
      ImGui::SameLine();
      ImGui::SetNextItemWidth(120);
      if (ImGui::SliderFloat("m/s", &v, 0.0f, 30.0f, "%.1f")) m_edit.speed = v, m_dirty = true;
      probe("speed");
    }
    int seed = int(m_edit.seed), k = m_edit.k, steps = m_edit.steps;
    float eta = float(m_edit.eta);
    ImGui::SetNextItemWidth(100);
    if (ImGui::InputInt("seed", &seed)) m_edit.seed = uint64_t(std::max(0, seed)), m_dirty = true;
    probe("seed");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(100);
    if (ImGui::SliderInt("K", &k, 1, studio::kMaxSamples)) m_edit.k = k, m_dirty = true;
    probe("K");
    ImGui::SetNextItemWidth(100);
    if (ImGui::SliderInt("steps (-1 default)", &steps, -1, 50))
      m_edit.steps = steps, m_dirty = true;
    probe("steps");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(100);
    if (ImGui::SliderFloat("eta (-1 default)", &eta, -1.0f, 1.0f, "%.2f"))
      m_edit.eta = eta, m_dirty = true;
    probe("eta");
    // Sampling temperature (docs/model.md "Diffusion"): x_T ~ N(0, S² I). Unticked = the model's
    // (1, the paper's sampler); S < 1 starts the samples nearer the centre and spreads them less.
    bool temperature = m_edit.noiseScale > 0;
    if (ImGui::Checkbox("temperature", &temperature))
      m_edit.noiseScale = temperature ? 1.0 : -1.0, m_dirty = true;
    probe("temperature-override");
    if (temperature) {
      float t = float(m_edit.noiseScale);
      ImGui::SameLine();
      ImGui::SetNextItemWidth(120);
      if (ImGui::SliderFloat("x_T std", &t, 0.05f, 1.5f, "%.2f"))
        m_edit.noiseScale = std::max(0.05f, t), m_dirty = true;
      probe("temperature");
    }
    // bf16 inference (docs/model.md "Precision"): replan with it on and off to see what the
    // rounding does to the samples.
    bool bf16 = m_edit.precision == "bf16";
    if (ImGui::Checkbox("bf16 products", &bf16))
      m_edit.precision = bf16 ? "bf16" : "fp32", m_dirty = true;
    probe("bf16");
    if (ImGui::Button("Replan")) {
      q.push(cmd::SetParams{m_edit, m_allScenes});
      m_dirty = false;
    }
    probe("replan");
    ImGui::SameLine();
    ImGui::Checkbox("apply to all scenes", &m_allScenes);
    probe("all-scenes");
    ImGui::SameLine();
    if (ImGui::Button("Reset to logged")) {
      q.push(cmd::ResetToLogged{m_allScenes});
      m_dirty = false;
    }
    probe("reset");
    const auto edits = s.whatIfEdits();
    if (edits.empty()) {
      ImGui::TextDisabled("showing the log's inputs");
    } else {
      std::string line;
      for (const auto& e : edits) line += (line.empty() ? "" : ", ") + e;
      ImGui::TextColored({1.0f, 0.8f, 0.3f, 1.0f}, "%s: %s",
                         s.whatIfScopedToScene() ? "this scene" : "all scenes", line.c_str());
    }
    const int m = s.firstPlanModel();
    if (m < 0 || !s.scene()) return;
    const auto& run = *s.plan(m)->run;
    const int sample = std::max(0, s.highlightedSample());
    ImGui::TextWrapped(
        "Drag a waypoint of sample %d at step %d to resume denoising from there "
        "(Metrics: click a row to pick the sample).",
        sample, s.step());
    if (s.edit(m)) {
      const auto& e = *s.edit(m);
      ImGui::Text("resumed: sample %d waypoint %d at step %d -> (%.1f, %.1f)", e.sample, e.pose,
                  e.step, e.x, e.y);
      ImGui::SameLine();
      if (ImGui::SmallButton("clear edit")) q.push(cmd::ClearEdit{});
      probe("clear-edit");
    }
    Canvas cv = beginCanvas("canvas");
    const int n = run.plan.trace.numSteps;
    const int step = std::min(s.step(), n);
    const auto bev = sessionBev(s, run, step);
    m_cache.draw(*cv.dl, cv.rect, bevKey(s, run, step, ctx), [&](ImDrawList& dl, const R::Rect& r) {
      R::drawBevContent(dl, r, bev, ctx.style);
    });
    const auto& layer = bev.layers.back();
    if (sample >= int(layer.samples.size())) {
      R::drawBevLabels(*cv.dl, cv.rect, bev, ctx.style);
      return;
    }
    const auto& cam = s.view().bev;
    const auto t = R::bevTransform(cv.rect, cam.centreX, cam.centreY, cam.span);
    const auto& tr = layer.samples[size_t(sample)];
    drawHighlight(*cv.dl, cv.rect, bev, layer, sample);
    R::drawBevLabels(*cv.dl, cv.rect, bev, ctx.style);  // over the highlight, under the handles
    // Waypoint handles; a drag starts on one and ends with a resume intent.
    for (int p = 0; p < tr.size(); ++p) {
      const ImVec2 px = t.toPixel(tr.poses[size_t(3 * p)], tr.poses[size_t(3 * p + 1)]);
      cv.dl->AddCircle(px, 6, IM_COL32(255, 255, 0, 255), 12, 2.0f);
      probeRect("waypoint" + std::to_string(p), {px.x - 6, px.y - 6, 12, 12});
    }
    if (cv.clicked && step < n) {
      m_dragPose = -1;
      float best = 10;
      for (int p = 0; p < tr.size(); ++p) {
        const ImVec2 px = t.toPixel(tr.poses[size_t(3 * p)], tr.poses[size_t(3 * p + 1)]);
        const float d = std::hypot(px.x - cv.mouse.x, px.y - cv.mouse.y);
        if (d < best) best = d, m_dragPose = p;
      }
    }
    if (m_dragPose >= 0 && cv.active) {
      const ImVec2 a =
          t.toPixel(tr.poses[size_t(3 * m_dragPose)], tr.poses[size_t(3 * m_dragPose + 1)]);
      cv.dl->AddLine(a, cv.mouse, IM_COL32(255, 255, 0, 255), 2.0f);
      cv.dl->AddCircleFilled(cv.mouse, 5, IM_COL32(255, 255, 0, 255));
    } else if (m_dragPose >= 0) {
      const ImVec2 p = bevPoint(cv, cam);
      studio::WaypointEdit e;
      e.step = step;
      e.sample = sample;
      e.pose = m_dragPose;
      e.x = p.x;
      e.y = p.y;
      q.push(cmd::Resume{m, e});
      m_dragPose = -1;
    } else if (fig::BevCamera c = cam; bevNavigate(cv, c)) {
      q.push(cmd::SetBevCamera{c});
    }
    if (step >= n)
      R::drawText(*cv.dl, ctx.style, {cv.rect.x + 6, cv.rect.y + cv.rect.h - 20}, ctx.style.dimText,
                  "step back (up/down) to an intermediate step to drag a waypoint");
  }

 private:
  studio::PlanParams m_edit;
  std::string m_token;
  bool m_dirty = false, m_allScenes = false;
  int m_dragPose = -1;
  RenderCache m_cache;
};
}  // namespace

std::unique_ptr<Panel> makeWhatIfPanel() {
  auto p = std::make_unique<WhatIfPanel>();
  p->open = false;
  return p;
}

}  // namespace td::panels
