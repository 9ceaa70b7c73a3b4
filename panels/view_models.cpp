// View-model adapters and denoising statistics (see view_models.hpp).
#include "panels/view_models.hpp"

#include <algorithm>
#include <cmath>

#include "panels/render_cache.hpp"
#include "renderers/views/filmstrip_view.hpp"

namespace td::panels {

namespace R = td::render;
namespace rt = td::engine::runtime;

R::BevView makeBevView(const R::figure::SceneVisual& s, const R::figure::ModelRun& run, int step,
                       const PanelContext& ctx, const td::app::SampleScores* scores) {
  R::BevView b =
      R::figure::sceneBev(s, ctx.bevCentreX, ctx.bevCentreY, ctx.bevSpan, ctx.annotations);
  const int n = run.plan.trace.numSteps;
  step = std::clamp(step, 0, n);
  b.numSteps = std::max(1, n);
  b.coloring = ctx.coloring;
  if (b.coloring == R::SampleColoring::kScore && (!scores || scores->samples.empty()))
    b.coloring = R::SampleColoring::kSample;  // nothing scored: fall back to sample colours
  if (b.coloring == R::SampleColoring::kStep)
    for (int e = 0; e <= step; ++e) b.layers.push_back(layerAt(run.plan, e));
  else
    b.layers.push_back(layerAt(run.plan, step));
  if (b.coloring == R::SampleColoring::kScore) {
    for (const auto& sc : scores->samples) b.scores.push_back(float(sc.score));
    b.scoreMin = 0;
    b.scoreMax = 1;
  }
  b.chosen = step == n ? run.plan.chosen : -1;
  b.title = "BEV  " + s.token + "  " + run.name + "  step " + std::to_string(step) + "/" +
            std::to_string(n);
  return b;
}

std::string bevKey(const R::figure::SceneVisual& s, const R::figure::ModelRun& run, int step,
                   const PanelContext& ctx, const void* scores) {
  return s.token + "@" + keyOf(&s) + "|" + run.name + "@" + keyOf(&run) + "|" +
         std::to_string(step) + "|" + std::to_string(int(ctx.coloring)) +
         (ctx.annotations ? "a" : "-") + "|" + keyOf(ctx.bevCentreX) + "," + keyOf(ctx.bevCentreY) +
         "," + keyOf(ctx.bevSpan) + "|" + keyOf(scores) + "|" + keyOf(ctx.style.fontScale);
}

void drawHighlight(ImDrawList& dl, const R::Rect& r, const R::BevView& v,
                   const R::SampleLayer& layer, int highlight) {
  if (highlight < 0 || highlight >= int(layer.samples.size())) return;
  const auto t = R::bevTransform(r, v.centreX, v.centreY, v.spanMetres);
  dl.PushClipRect(r.min(), r.max(), true);
  R::drawTrajectory(dl, t, layer.samples[size_t(highlight)], IM_COL32(255, 255, 0, 255), 4.0f, true,
                    true);
  dl.PopClipRect();
}

R::CameraView makeCameraView(const R::figure::SceneVisual& s, const R::figure::ModelRun& run,
                             int step, const PanelContext& ctx, int highlight) {
  R::CameraView c;
  c.texture = ctx.cameraTexture;
  c.imageWidth = s.camera.width;
  c.imageHeight = s.camera.height;
  c.layout = R::stitchLayout(s.calibration);
  const int n = run.plan.trace.numSteps;
  const R::SampleLayer L = layerAt(run.plan, step);
  for (size_t k = 0; k < L.samples.size(); ++k)
    c.trajectories.push_back(
        {L.samples[k], R::categoricalColor(int(k), 170), 1.5f, k == 0 ? "samples" : ""});
  c.trajectories.push_back({s.target, ctx.style.target, 3.0f, "target"});
  if (step >= n && run.plan.chosen < int(L.samples.size()))
    c.trajectories.push_back(
        {L.samples[size_t(run.plan.chosen)], ctx.style.chosen, 3.0f, "chosen plan"});
  if (highlight >= 0 && highlight < int(L.samples.size()))
    c.trajectories.push_back(
        {L.samples[size_t(highlight)], IM_COL32(255, 255, 0, 255), 3.5f, "highlighted"});
  c.title = "front cameras  step " + std::to_string(std::min(step, n)) + "/" + std::to_string(n);
  return c;
}

StepStats stepStats(const td::engine::diffusion::StepTrace& tr) {
  StepStats st;
  const int S = tr.numSteps, K = tr.numSamples, T = tr.numPoses;
  if (S <= 0 || K <= 0 || T <= 0 || tr.xt.size() < size_t(S + 1) * K * T * 3) return st;
  for (int s = 1; s <= S; ++s) {
    double sum = 0, mx = 0;
    for (int k = 0; k < K; ++k) {
      const float* a = tr.xtAt(s - 1, k);
      const float* b = tr.xtAt(s, k);
      for (int p = 0; p < T; ++p) {
        const double d = std::hypot(b[3 * p] - a[3 * p], b[3 * p + 1] - a[3 * p + 1]);
        sum += d;
        mx = std::max(mx, d);
      }
    }
    st.meanMove.push_back(float(sum / (K * T)));
    st.maxMove.push_back(float(mx));
  }
  for (int s = 0; s <= S; ++s) {
    double sum = 0;
    int pairs = 0;
    for (int i = 0; i < K; ++i)
      for (int j = i + 1; j < K; ++j) {
        const float* a = tr.xtAt(s, i);
        const float* b = tr.xtAt(s, j);
        double ade = 0;
        for (int p = 0; p < T; ++p)
          ade += std::hypot(b[3 * p] - a[3 * p], b[3 * p + 1] - a[3 * p + 1]);
        sum += ade / T;
        ++pairs;
      }
    st.spread.push_back(pairs ? float(sum / pairs) : 0.0f);
  }
  return st;
}

int nearestSample(const R::SampleLayer& layer, float x, float y, float maxMetres) {
  int best = -1;
  double bestD = maxMetres;
  for (size_t k = 0; k < layer.samples.size(); ++k) {
    const auto& t = layer.samples[k];
    for (int p = 0; p < t.size(); ++p) {
      const double d = std::hypot(t.poses[size_t(3 * p)] - x, t.poses[size_t(3 * p + 1)] - y);
      if (d < bestD) bestD = d, best = int(k);
    }
  }
  return best;
}

}  // namespace td::panels
