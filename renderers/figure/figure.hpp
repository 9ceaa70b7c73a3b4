// Figures: a layout of views (columns = model runs, rows = views) drawn off screen into one image,
// the recipe file that pins a figure down, PNG batches and MP4 videos (denoising steps or scenes).
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "renderers/figure/scene_visual.hpp"
#include "renderers/imgui/imgui_gl3.hpp"
#include "renderers/views/bev_view.hpp"
#include "renderers/views/view_common.hpp"

namespace td::render::figure {

// Sample `i` of a plan's final output as a trajectory.
Trajectory planTrajectory(const engine::runtime::PlanResult& p, int i);
// The samples at trace entry `step` (clamped at 0; entry numSteps and beyond is the plan's own output).
SampleLayer layerAt(const engine::runtime::PlanResult& p, int step);
// The scene half of a BEV view model (framing, LiDAR underlay, eval-only annotations, target), shared
// by exported figures and the studio's BEV panels; callers add the samples and colouring.
BevView sceneBev(const SceneVisual& s, double centreX, double centreY, double spanMetres,
                 bool showAnnotations);

// bev | cameras | heatmap | attention | filmstrip | panel-grid (expands to cameras, bev +
// attention, heatmap, filmstrip). Throws Error naming an unknown view (the CLI maps it to exit 1).
std::vector<std::string> expandViews(const std::vector<std::string>& views);
extern const std::vector<std::string> kViewNames;

struct FigureOptions {
  std::vector<std::string> views{"bev"};
  int width = 1600, height = 900;
  int step = -1;  // trace entry shown in BEV/cameras (0 = noise, numSteps = final); -1: final
  SampleColoring coloring = SampleColoring::kSample;
  bool annotations = false;  // eval-only layers in the BEV
  float bevSpan = 64.0f, bevCentreX = 12.0f, bevCentreY = 0.0f;
  std::string attentionModule = "qformer.cross";
  int attentionLayer = 0, attentionHead = -1, attentionQuery = 0, attentionStep = -1;
  bool rollout = false;  // attention: DiT waypoint query rolled out through the Q-former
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

// Off screen: uploads the camera texture and renders the figure to RGB.
Image8 renderFigure(imgui::OffscreenImGui& renderer, const FigureOptions& opt,
                    const SceneVisual& scene, const std::vector<ModelRun>& runs);

// Collects MP4 frames (OpenCV VideoWriter, mp4v) and writes them to a temp name, then renames.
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
//    "style": {"color_by": "sample|step|score", "annotations": bool, "colormap": "viridis",
//              "bev_span": m, "font_scale": f}, "attention":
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

// Runs a recipe: loads the checkpoints (or the random-init model), the scenes, renders and writes
// the PNG(s) / the MP4. Returns the written paths. Throws Error with one clear line on bad input.
std::vector<std::string> runRecipe(const Recipe& recipe);

}  // namespace td::render::figure
