// View-model adapters and denoising statistics (see view_models.hpp).
#include "panels/view_models.hpp"

#include <algorithm>
#include <cmath>

#include "panels/render_cache.hpp"
#include "studio/session.hpp"
#include "renderers/views/filmstrip_view.hpp"

namespace td::panels {

namespace R = td::render;
namespace rt = td::engine::runtime;

R::BevView sessionBev(const Session& s, const fig::ModelRun& run, int step) {
  const auto& v = s.view();
  return fig::bevOf(*s.scene(), run, step, v.bev, fig::effectiveColoring(run, step, v.coloring),
                    v.annotations);
}

std::string bevKey(const Session& s, const fig::ModelRun& run, int step, const PanelContext& ctx) {
  const auto& v = s.view();
  return s.scene()->token + "@" + keyOf(s.scene().get()) + "|" + run.name + "@" + keyOf(&run) +
         "|" + std::to_string(step) + "|" +
         std::to_string(int(fig::effectiveColoring(run, step, v.coloring))) +
         (v.annotations ? "a" : "-") + "|" + keyOf(v.bev.centreX) + "," + keyOf(v.bev.centreY) +
         "," + keyOf(v.bev.span) + "|" + keyOf(ctx.style.fontScale);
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
  if (tr.x0.size() >= size_t(S) * K * T * 3)
    for (int s = 1; s < S; ++s) {
      double sum = 0;
      for (int k = 0; k < K; ++k) {
        const float* a = tr.x0At(s - 1, k);
        const float* b = tr.x0At(s, k);
        for (int p = 0; p < T; ++p) sum += std::hypot(b[3 * p] - a[3 * p], b[3 * p + 1] - a[3 * p + 1]);
      }
      st.x0Move.push_back(float(sum / (K * T)));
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
