// Denoising filmstrip: small multiples of the K-sample set at each denoising step (x_t of the
// trace).
#pragma once
#include <string>
#include <vector>

#include "engine/diffusion/step_trace.hpp"
#include "renderers/views/bev_view.hpp"

namespace td::render {

struct FilmstripView {
  td::engine::diffusion::StepTrace trace;  // x_t for steps 0..numSteps
  Trajectory target;
  int chosen = -1;
  std::vector<int> steps;  // which trace entries to show; empty: up to `maxFrames` evenly spaced
  int maxFrames = 8;
  bool showX0 = false;  // the predicted clean trajectories x̂₀ of each intermediate step, dashed
  float centreX = 14.0f, centreY = 0.0f, spanMetres = 44.0f;
  std::string title;
};

// The trace entries a filmstrip shows (always includes the first and the last).
std::vector<int> filmstripSteps(const FilmstripView& view);
// Layer `entry` of the trace as BEV trajectories.
SampleLayer traceLayer(const td::engine::diffusion::StepTrace& trace, int entry);

void drawFilmstrip(ImDrawList& dl, const Rect& r, const FilmstripView& view, const Style& style);

}  // namespace td::render
