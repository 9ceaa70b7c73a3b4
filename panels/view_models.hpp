// Adapters from the session's plain results to the renderers' view models (BEV, cameras), and the
// "did the denoiser do anything" statistics of a step trace.
#pragma once
#include <string>
#include <vector>

#include "app/session.hpp"
#include "panels/panel.hpp"
#include "renderers/figure/figure.hpp"
#include "renderers/views/bev_view.hpp"
#include "renderers/views/camera_view.hpp"

namespace td::panels {

// The plan's samples as trajectories, shared with exported figures (renderers/figure/figure.hpp).
using td::render::figure::layerAt;
using td::render::figure::planTrajectory;

// A BEV of one model run at `step`, with the linked camera and styling of `ctx`; scores (if any)
// colour samples in kScore mode. `highlight` >= 0 draws that sample on top, thick.
td::render::BevView makeBevView(const td::render::figure::SceneVisual& scene,
                                const td::render::figure::ModelRun& run, int step,
                                const PanelContext& ctx, const td::app::SampleScores* scores);
void drawHighlight(ImDrawList& dl, const td::render::Rect& r, const td::render::BevView& v,
                   const td::render::SampleLayer& layer, int highlight);

// The render-cache key of a BEV of `run` at `step` under ctx's camera and styling (panels/
// render_cache.hpp): every input that changes its pixels.
std::string bevKey(const td::render::figure::SceneVisual& scene,
                   const td::render::figure::ModelRun& run, int step, const PanelContext& ctx,
                   const void* scores);

td::render::CameraView makeCameraView(const td::render::figure::SceneVisual& scene,
                                      const td::render::figure::ModelRun& run, int step,
                                      const PanelContext& ctx, int highlight);

// Per denoising step s = 1..S: the mean and max over samples and waypoints of the (x, y) movement
// |x_s - x_{s-1}|, and the spread between samples at each entry s = 0..S (mean pairwise ADE over
// the (x, y) waypoints). DiffusionDrive #85 shows why: a sampler that does not denoise moves
// nothing.
struct StepStats {
  std::vector<float> meanMove, maxMove;  // size S (index s-1 is step s)
  std::vector<float> spread;             // size S + 1
};
StepStats stepStats(const td::engine::diffusion::StepTrace& trace);

// The index of the sample of `layer` with the waypoint nearest to the ego-frame point
// (x, y), or -1 if none lies within `maxMetres`.
int nearestSample(const td::render::SampleLayer& layer, float x, float y, float maxMetres);

}  // namespace td::panels
