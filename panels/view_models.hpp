// The panels' side of the view models: the one BEV / cameras builder of renderers/figure applied to
// the session's view settings, render-cache keys, and the "did the denoiser do anything"
// statistics of a step trace.
#pragma once
#include <string>
#include <vector>

#include "panels/panel.hpp"
#include "renderers/figure/figure.hpp"
#include "renderers/views/bev_view.hpp"
#include "renderers/views/camera_view.hpp"

namespace td::panels {

using td::render::figure::layerAt;
using td::render::figure::planTrajectory;

// The BEV of `run` at `step` as the session's view settings show it (fig::bevOf; colouring by
// score falls back to sample colours where the step was not scored), the same view model an export
// of this view draws.
td::render::BevView sessionBev(const Session& s, const fig::ModelRun& run, int step);
// `highlight` >= 0 draws that sample of `layer` on top, thick.
void drawHighlight(ImDrawList& dl, const td::render::Rect& r, const td::render::BevView& v,
                   const td::render::SampleLayer& layer, int highlight);

// The render-cache key of a BEV of `run` at `step` under the session's view settings (panels/
// render_cache.hpp): every input that changes its pixels.
std::string bevKey(const Session& s, const fig::ModelRun& run, int step, const PanelContext& ctx);

// Per denoising step s = 1..S: the mean and max over samples and waypoints of the (x, y) movement
// |x_s - x_{s-1}|, and the spread between samples at each entry s = 0..S (mean pairwise ADE over
// the (x, y) waypoints). DiffusionDrive #85 shows why: a sampler that does not denoise moves
// nothing.
struct StepStats {
  std::vector<float> meanMove, maxMove;  // size S (index s-1 is step s)
  std::vector<float> spread;             // size S + 1
  // |x̂₀_s - x̂₀_{s-1}|: how much the denoiser's prediction of the clean trajectory still changes
  // (index s-1 compares steps s-1 and s, s = 1..S-1; empty without x̂₀ in the trace).
  std::vector<float> x0Move;
};
StepStats stepStats(const td::engine::diffusion::StepTrace& trace);

// The index of the sample of `layer` with the waypoint nearest to the ego-frame point
// (x, y), or -1 if none lies within `maxMetres`.
int nearestSample(const td::render::SampleLayer& layer, float x, float y, float maxMetres);

}  // namespace td::panels
