// Figures: a layout of views (columns = model runs, rows = views) drawn into one ImDrawList, the
// view-model builders the studio's panels share (one BEV, one attention view), and the recipe file
// that pins a figure down. Off-screen rendering and video writing: figure_render.hpp.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "renderers/figure/scene_visual.hpp"
#include "renderers/views/attention_view.hpp"
#include "renderers/views/bev_view.hpp"
#include "renderers/views/camera_view.hpp"
#include "renderers/views/view_common.hpp"

namespace td::render::figure {

// Sample `i` of a plan's final output as a trajectory.
Trajectory planTrajectory(const engine::runtime::PlanResult& p, int i);
// The samples at trace entry `step` (clamped at 0; entry numSteps and beyond is the plan's own output).
SampleLayer layerAt(const engine::runtime::PlanResult& p, int step);

// A BEV camera: the ego-frame point at the view's centre and the metres its shorter side spans.
struct BevCamera {
  float centreX = 12.0f, centreY = 0.0f, span = 64.0f;
  bool operator==(const BevCamera& o) const {
    return centreX == o.centreX && centreY == o.centreY && span == o.span;
  }
};
// The default BEV camera (12 m ahead of the ego, 64 m across): figures, recipes, the studio's
// "reset view" and its settings all start here.
inline constexpr BevCamera kDefaultBevCamera{};

// The scene half of a BEV view model (framing, LiDAR underlay, eval-only annotations, target).
BevView sceneBev(const SceneVisual& s, const BevCamera& camera, bool showAnnotations);
// The predicted clean trajectories x̂₀ of every sample at trace entry `step` (< numSteps), dashed in
// the sample colours, over a BEV of `v` drawn in `r` (nothing at the final step or without x̂₀).
void drawX0(ImDrawList& dl, const Rect& r, const BevView& v, const ModelRun& run, int step);
// The colouring a BEV of `run` at `step` gets when `wanted` is asked for: kScore falls back to
// kSample where the samples of that step were not scored (the studio and its exports agree).
SampleColoring effectiveColoring(const ModelRun& run, int step, SampleColoring wanted);
// The BEV view model of one run at trace entry `step` (clamped to 0..numSteps): the one builder
// behind exported figures and every BEV-like studio panel. kScore reads run.stepScores[step] and
// throws Error naming the scene when they are missing (use effectiveColoring to fall back).
BevView bevOf(const SceneVisual& s, const ModelRun& run, int step, const BevCamera& camera,
              SampleColoring coloring, bool showAnnotations);

// The cameras view model of one run at `step`: all samples of that step projected in, the target,
// the chosen plan at the final step and, when `highlight` >= 0, that sample on top; with `showX0`
// the predicted clean trajectories x̂₀ of an intermediate step too (thin, white).
CameraView camerasOf(const SceneVisual& s, const ModelRun& run, int step, ImTextureID texture,
                     const Style& style, int highlight = -1, bool showX0 = false);

// Which captured attention map an attention view shows.
struct AttentionSelection {
  std::string module = "qformer.cross";
  int layer = 0, head = -1, query = 0;
  int step = -1;  // denoising step of per-step maps (DiT); -1: the last captured
  bool rollout = false;  // DiT waypoint query rolled out through the Q-former
  bool operator==(const AttentionSelection& o) const {
    return module == o.module && layer == o.layer && head == o.head && query == o.query &&
           step == o.step && rollout == o.rollout;
  }
};
// `sel` following trace entry `step` where its module is captured per denoising step (the DiT's),
// clamped to the captured steps; unchanged for once-per-plan maps. The studio panel and its
// exports both show this map.
AttentionSelection attentionAtStep(AttentionSelection sel, const ModelRun& run, int step);
// The attention view model over `bev` (its underlay); throws Error naming what is missing.
AttentionView attentionOf(const SceneVisual& s, const ModelRun& run, const AttentionSelection& sel,
                          BevView bev);

// bev | cameras | heatmap | attention | filmstrip | panel-grid (expands to cameras, bev +
// attention side by side, heatmap + filmstrip side by side). Throws Error naming an unknown view (the CLI maps it to exit 1).
std::vector<std::string> expandViews(const std::vector<std::string>& views);
extern const std::vector<std::string> kViewNames;

struct FigureOptions {
  std::vector<std::string> views{"bev"};
  int width = 1600, height = 900;
  int step = -1;  // trace entry shown in BEV/cameras (0 = noise, numSteps = final); -1: final
  SampleColoring coloring = SampleColoring::kSample;
  bool annotations = false;  // eval-only layers in the BEV
  BevCamera bev = kDefaultBevCamera;
  AttentionSelection attention;
  bool showX0 = false;  // x̂₀ beside x_t at intermediate steps (BEV, cameras, filmstrip)
  Style style;
};

// A view's rectangle in a figure.
struct PanelRect {
  std::string view;
  int column = 0;
  Rect rect;
};
// Columns side by side (one per run), each a stack of the expanded views; cameras get their image
// aspect, the rest share the remaining height by weight. Deterministic for a given input.
std::vector<PanelRect> layoutFigure(const FigureOptions& opt, int columns, double cameraAspect);

// Draws the whole figure (the caller owns the ImDrawList and the textures: `cameraTexture` is the
// scene's stitched image). This is the call the studio and the exporter share.
void drawFigure(ImDrawList& dl, const FigureOptions& opt, const SceneVisual& scene,
                const std::vector<ModelRun>& runs, ImTextureID cameraTexture);

// Collects MP4 frames (OpenCV VideoWriter on Debian's FFmpeg: H.264 through libx264,
// which browsers and slide tools play) and writes them to a temp name, then renames.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, double fps);
  ~VideoWriter();
  void add(const Image8& frame);
  void close();
  int frames() const { return m_frames; }

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
  std::string m_path, m_tmp;
  int m_width, m_height, m_frames = 0;
};

// A figure recipe (JSON): everything needed to redo a figure.
//   {"data": DIR, "tokens": [..] | "worst": {"csv": FILE, "n": N, "column": "score"},
//    "checkpoints": [..], "random_init": "tiny", "init_seed": 0,
//    "views": [..], "size": [W, H], "step": S, "k": K, "seed": N, "steps": S, "eta": E,
//    "noise_scale": T (sampling temperature, -1 = the model's),
//    "style": {"color_by": "sample|step|score", "annotations": bool, "colormap": "viridis",
//              "bev_span": m, "bev_centre_x": m, "bev_centre_y": m, "font_scale": f,
//              "show_x0": bool}, "attention":
//              {"module","layer","head","query","step","rollout"},
//    "out": "fig.png" (a "{token}" in it names batch files), "video": "out.mp4", "video_mode":
//    "steps|scenes", "fps": 4}
struct Recipe {
  std::string data;
  std::vector<std::string> tokens;
  std::string worstCsv, worstColumn = "score";
  int worstN = 0;
  std::vector<std::string> checkpoints;
  std::string randomInit;
  uint64_t initSeed = 0;
  FigureOptions figure;
  int k = 10, steps = -1;
  double eta = -1;
  double noiseScale = -1;  // sampling temperature (PlanRequest::noiseScale); -1: the model's
  uint64_t seed = 0;
  std::string out, video, videoMode = "steps";
  double fps = 4;
};
// Throws InputError naming `file` and the field at fault.
Recipe recipeFromJson(const nlohmann::json& j, const std::string& file);
nlohmann::json recipeToJson(const Recipe& r);
// Tokens of the `n` lowest values of `column` in an eval CSV (header row with a "token" column).
std::vector<std::string> worstTokens(const std::string& csvPath, const std::string& column, int n);
// The output path of one token in a batch ("{token}" replaced, or "_<token>" before the extension).
std::string batchPath(const std::string& out, const std::string& token, bool batch);

}  // namespace td::render::figure
