// The studio's plain state values: sampling parameters and what-if inputs, a dragged waypoint, the
// view settings every view and export share, and export requests. No GL, no tensors.
#pragma once
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "renderers/figure/figure.hpp"

namespace td::studio {

namespace fig = td::render::figure;

// The most samples the studio plans per scene (the What-if slider, the session and --k agree).
constexpr int kMaxSamples = 64;

// The sampling parameters a plan depends on, and the what-if input overrides.
struct PlanParams {
  int k = 10;
  int steps = -1;     // DDIM steps; -1: the model's default
  double eta = -1;    // -1: the model's default
  // Sampling temperature: x_T ~ N(0, noiseScale² I); -1: the model's default (1, the paper's sampler).
  double noiseScale = -1;
  uint64_t seed = 0;
  int command = -1;   // driving command override 0..3 (left, forward, right, unknown); -1: logged
  double speed = -1;  // ego speed override in m/s; < 0: logged
  std::string precision = "fp32";  // fp32 or bf16 inference (PlanRequest::precision)
  auto tie() const { return std::tie(k, steps, eta, noiseScale, seed, command, speed, precision); }
  bool operator<(const PlanParams& o) const { return tie() < o.tie(); }
  bool operator==(const PlanParams& o) const { return tie() == o.tie(); }
  bool operator!=(const PlanParams& o) const { return !(*this == o); }
  // The same parameters with the log's inputs (no command or speed override).
  PlanParams logged() const {
    PlanParams p = *this;
    p.command = -1;
    p.speed = -1;
    return p;
  }
};
// The names of the driving commands (index = PlanParams::command).
inline const char* commandName(int c) {
  static const char* names[] = {"left", "forward", "right", "unknown"};
  return c >= 0 && c < 4 ? names[c] : "logged";
}

// A waypoint dragged at denoising step `step` (trace entry) of `sample`: denoising resumes there.
struct WaypointEdit {
  int step = 0, sample = 0, pose = 0;
  float x = 0, y = 0;
  auto tie() const { return std::tie(step, sample, pose, x, y); }
  bool operator<(const WaypointEdit& o) const { return tie() < o.tie(); }
  bool operator==(const WaypointEdit& o) const { return tie() == o.tie(); }
};

// How the views show the plans, owned by the Session so that the screen, exports and recipes agree.
struct ViewSettings {
  fig::BevCamera bev = fig::kDefaultBevCamera;  // linked across the BEV, compare and what-if views
  td::render::SampleColoring coloring = td::render::SampleColoring::kSample;
  bool annotations = false;                     // eval-only layers in the BEV
  fig::AttentionSelection attention = defaultAttention();
  bool showX0 = false;  // the predicted clean trajectory x̂₀ beside x_t at intermediate steps
  // The attention view a new session opens on: the first waypoint query of the DiT rolled out
  // through the Q-former onto the BEV cells (where that waypoint looks), rather than the first
  // module captured (the encoder's layer-0 self-attention head mean is nearly uniform: a flat
  // square).
  static fig::AttentionSelection defaultAttention() {
    fig::AttentionSelection a;
    a.module = "qformer.cross";
    a.rollout = true;
    return a;
  }
  bool operator==(const ViewSettings& o) const {
    return bev == o.bev && coloring == o.coloring && annotations == o.annotations &&
           attention == o.attention && showX0 == o.showX0;
  }
};

// A dataset, checkpoint or training run opened before (File > Open's recent list).
struct RecentFile {
  std::string kind;  // "dataset", "checkpoint" or "run"
  std::string path;
  bool operator==(const RecentFile& o) const { return kind == o.kind && path == o.path; }
};
constexpr size_t kMaxRecent = 12;

// An export of what is on screen: the current scene, step, checkpoints and view settings as a PNG
// figure, an MP4 of the denoising steps, or a recipe `trajdiff render --recipe` redoes.
struct ExportRequest {
  enum class Kind { kPng, kVideo, kRecipe };
  Kind kind = Kind::kPng;
  std::string path;
  std::vector<std::string> views{"bev"};
  double fps = 4;  // video
  int width = 0, height = 0;  // figure size; 0: the studio window's
};

// An export on the app's export thread, as the Export panel shows it.
struct ExportStatus {
  bool running = false;    // one is rendering or waiting its turn
  std::string path;        // the one rendering
  int done = 0, total = 0;  // its frames rendered / to render
  size_t queued = 0;       // waiting behind it
  std::string lastError;   // of the last export that ended ("" when it succeeded)
};

}  // namespace td::studio
