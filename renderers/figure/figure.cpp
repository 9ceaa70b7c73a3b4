// Figure layout, the shared view-model builders, drawing, recipes and batches.
#include "renderers/figure/figure.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "engine/core/error.hpp"
#include "renderers/views/attention_view.hpp"
#include "renderers/views/camera_view.hpp"
#include "renderers/views/filmstrip_view.hpp"
#include "renderers/views/heatmap_view.hpp"

namespace td::render::figure {

namespace rt = td::engine::runtime;
using nlohmann::json;
using td::engine::Error;
using td::engine::InputError;

const std::vector<std::string> kViewNames = {"bev",       "cameras",   "heatmap",
                                             "attention", "filmstrip", "panel-grid"};

std::vector<std::string> expandViews(const std::vector<std::string>& views) {
  std::vector<std::string> out;
  for (const auto& v : views) {
    if (v == "panel-grid") {
      for (const char* p : {"cameras", "bev+attention", "heatmap+filmstrip"}) out.push_back(p);
    } else if (std::find(kViewNames.begin(), kViewNames.end(), v) != kViewNames.end()) {
      out.push_back(v);
    } else {
      throw Error("unknown view '" + v +
                  "' (bev, cameras, heatmap, attention, filmstrip, panel-grid)");
    }
  }
  if (out.empty())
    throw Error("no view given (bev, cameras, heatmap, attention, filmstrip, panel-grid)");
  return out;
}

namespace {
double viewWeight(const std::string& v) {
  if (v == "heatmap+filmstrip") return 1.2;  // side by side: the heatmaps get the row's height
  if (v == "heatmap") return 0.8;
  if (v == "filmstrip") return 0.7;
  return 1.6;  // bev, attention, bev+attention
}
constexpr float kHeaderPx = 22.0f;
}  // namespace

std::vector<PanelRect> layoutFigure(const FigureOptions& opt, int columns, double cameraAspect) {
  const auto rows = expandViews(opt.views);
  std::vector<PanelRect> out;
  columns = std::max(columns, 1);
  const float colW = float(opt.width) / columns;
  for (int c = 0; c < columns; ++c) {
    Rect col{c * colW, kHeaderPx, colW, float(opt.height) - kHeaderPx};
    float camH = 0;
    double weights = 0;
    for (const auto& v : rows) {
      if (v == "cameras")
        camH += std::min(float(colW / std::max(cameraAspect, 0.1)), 0.45f * col.h);
      else
        weights += viewWeight(v);
    }
    if (weights == 0 && camH > 0) camH = col.h;  // cameras alone fill the column
    const float rest = std::max(0.0f, col.h - camH);
    float y = col.y;
    for (const auto& v : rows) {
      float h;
      if (v == "cameras")
        h = weights == 0 ? camH / std::count(rows.begin(), rows.end(), "cameras")
                         : std::min(float(colW / std::max(cameraAspect, 0.1)), 0.45f * col.h);
      else
        h = float(rest * viewWeight(v) / weights);
      Rect r{std::round(col.x), std::round(y), std::round(colW), std::round(h)};
      if (v == "bev+attention") {
        out.push_back({"bev", c, Rect{r.x, r.y, std::round(r.w / 2), r.h}.inset(2)});
        out.push_back(
            {"attention", c,
             Rect{r.x + std::round(r.w / 2), r.y, r.w - std::round(r.w / 2), r.h}.inset(2)});
      } else if (v == "heatmap+filmstrip") {
        const float hw = std::round(r.w * 0.6f);
        out.push_back({"heatmap", c, Rect{r.x, r.y, hw, r.h}.inset(2)});
        out.push_back({"filmstrip", c, Rect{r.x + hw, r.y, r.w - hw, r.h}.inset(2)});
      } else {
        out.push_back({v, c, r.inset(2)});
      }
      y += h;
    }
  }
  return out;
}

Trajectory planTrajectory(const rt::PlanResult& p, int i) {
  const float* t = p.trajectory(i);
  return Trajectory{std::vector<float>(t, t + size_t(p.numPoses) * 3)};
}

SampleLayer layerAt(const rt::PlanResult& p, int step) {
  const int n = p.trace.numSteps;
  if (step >= n || p.trace.xt.empty()) {  // the final set is the plan's own output
    SampleLayer L;
    L.step = n;
    for (int i = 0; i < p.k; ++i) L.samples.push_back(planTrajectory(p, i));
    return L;
  }
  return traceLayer(p.trace, std::max(0, step));
}

BevView sceneBev(const SceneVisual& s, const BevCamera& camera, bool showAnnotations) {
  BevView b;
  b.centreX = camera.centreX;
  b.centreY = camera.centreY;
  b.spanMetres = camera.span;
  b.lidarBins = s.lidarBins;
  b.lidarRange = s.lidarRange;
  b.lidar = s.lidar;
  b.annotations = s.annotations;
  b.annotations.show = showAnnotations;
  b.target = s.target;
  return b;
}

namespace {

int finalStep(const rt::PlanResult& p) {
  return p.trace.numSteps;
}
int shownStep(const FigureOptions& o, const rt::PlanResult& p) {
  if (o.step < 0) return finalStep(p);
  if (o.step > finalStep(p))
    throw Error("step " + std::to_string(o.step) + " is beyond the last denoising step " +
                std::to_string(finalStep(p)));
  return o.step;
}


}  // namespace

SampleColoring effectiveColoring(const ModelRun& run, int step, SampleColoring wanted) {
  step = std::clamp(step, 0, finalStep(run.plan));
  return wanted == SampleColoring::kScore && !run.scoredAt(step) ? SampleColoring::kSample : wanted;
}

BevView bevOf(const SceneVisual& s, const ModelRun& run, int step, const BevCamera& camera,
              SampleColoring coloring, bool showAnnotations) {
  BevView b = sceneBev(s, camera, showAnnotations);
  b.coloring = coloring;
  step = std::clamp(step, 0, finalStep(run.plan));
  b.numSteps = std::max(1, finalStep(run.plan));
  if (coloring == SampleColoring::kStep)
    for (int e = 0; e <= step; ++e) b.layers.push_back(layerAt(run.plan, e));
  else
    b.layers.push_back(layerAt(run.plan, step));
  if (coloring == SampleColoring::kScore) {
    // The real NAVSIM PDM score of every drawn sample at this step, against the scene's eval-only
    // annotations (scored by the studio core); never a model input, never made up here.
    if (!run.scoredAt(step))
      throw Error("scene '" + s.token + "': colouring by score needs the PDM scores of " +
                  run.name + " at step " + std::to_string(step) +
                  (run.scoreError.empty() ? std::string() : " (" + run.scoreError + ")"));
    b.scores = run.stepScores[size_t(step)];
    b.scoreMin = 0;
    b.scoreMax = 1;
    b.scoreLabel = "PDMS (eval only)";
  }
  b.chosen = step == finalStep(run.plan) ? run.plan.chosen : -1;
  b.title = "BEV  " + s.token;
  return b;
}

CameraView camerasOf(const SceneVisual& s, const ModelRun& run, int step, ImTextureID tex,
                     const Style& style, int highlight, bool showX0) {
  CameraView c;
  c.texture = tex;
  c.imageWidth = s.camera.width;
  c.imageHeight = s.camera.height;
  c.layout = stitchLayout(s.calibration);
  step = std::clamp(step, 0, finalStep(run.plan));
  const SampleLayer L = layerAt(run.plan, step);
  for (size_t k = 0; k < L.samples.size(); ++k)
    c.trajectories.push_back(
        {L.samples[k], categoricalColor(int(k), 170), 1.5f, k == 0 ? "samples" : ""});
  const auto& tr = run.plan.trace;
  if (showX0 && step < tr.numSteps &&
      tr.x0.size() >= size_t(tr.numSteps) * tr.numSamples * tr.numPoses * 3)
    for (int k = 0; k < tr.numSamples; ++k) {
      const float* p = tr.x0At(step, k);
      c.trajectories.push_back({Trajectory{std::vector<float>(p, p + size_t(tr.numPoses) * 3)},
                                IM_COL32(255, 255, 255, 150), 1.0f, k == 0 ? "x0 pred" : ""});
    }
  c.trajectories.push_back({s.target, style.target, 3.0f, "target"});
  if (step == finalStep(run.plan) && run.plan.chosen < int(L.samples.size()))
    c.trajectories.push_back(
        {L.samples[size_t(run.plan.chosen)], style.chosen, 3.0f, "chosen plan"});
  if (highlight >= 0 && highlight < int(L.samples.size()))
    c.trajectories.push_back(
        {L.samples[size_t(highlight)], IM_COL32(255, 255, 0, 255), 3.5f, "highlighted"});
  c.title =
      "front cameras  step " + std::to_string(step) + "/" + std::to_string(finalStep(run.plan));
  return c;
}

AttentionSelection attentionAtStep(AttentionSelection sel, const ModelRun& run, int step) {
  const std::string module = sel.rollout ? "dit.cross" : sel.module;
  int last = -1;
  for (const auto& m : run.plan.attention)
    if (m.module == module && m.step >= 0) last = std::max(last, m.step);
  if (last >= 0) sel.step = std::clamp(step, 0, last);
  return sel;
}

AttentionView attentionOf(const SceneVisual& s, const ModelRun& run, const AttentionSelection& o,
                          BevView bev) {
  AttentionView a;
  a.bev = std::move(bev);
  a.bev.title = "attention";
  a.gridRange = s.lidarRange;
  const auto& maps = run.plan.attention;
  std::string available;
  for (const auto& m : maps)
    if (available.find(m.module + " ") == std::string::npos) available += m.module + " ";
  if (o.rollout) {
    const auto* dit = findAttention(maps, "dit.cross", o.layer, o.step);
    const auto* qf = findAttention(maps, "qformer.cross", 0, -1);
    if (!dit || !qf)
      throw Error(
          "attention rollout needs dit.cross and qformer.cross captures (have: " + available + ")");
    a.weights = attentionRollout(*dit, *qf, std::min(o.query, dit->queries - 1));
    a.label = "rollout dit.cross L" + std::to_string(o.layer) + " step " +
              std::to_string(dit->step) + " -> qformer.cross, query " +
              std::to_string(std::min(o.query, dit->queries - 1));
  } else {
    const auto* m = findAttention(maps, o.module, o.layer, o.step);
    if (!m)
      throw Error("no captured attention '" + o.module + "' layer " + std::to_string(o.layer) +
                  (o.step >= 0 ? " step " + std::to_string(o.step) : std::string()) +
                  " (have: " + available + ")");
    const int query = std::min(o.query, m->queries - 1);
    a.weights = attentionRow(*m, std::min(o.head, m->heads - 1), query);
    a.label = m->module + " L" + std::to_string(m->layer) +
              (m->step >= 0 ? " step " + std::to_string(m->step) : "") + " head " +
              (o.head < 0 ? std::string("mean") : std::to_string(std::min(o.head, m->heads - 1))) +
              " query " + std::to_string(query);
  }
  // TB-DiT's BEV memory is the flattened TrajBEV grid ([x][y], row-major) followed by one ego token
  // (engine/model/tb_dit.cpp): show the grid, report the ego token's share in the label.
  int side = int(std::lround(std::sqrt(double(a.weights.size()))));
  if (side * side != int(a.weights.size()) && !a.weights.empty()) {
    side = int(std::lround(std::sqrt(double(a.weights.size() - 1))));
    if (side * side + 1 == int(a.weights.size())) {
      a.label += "  (ego token " + formatValue(a.weights.back(), 3) + ")";
      a.weights.pop_back();
    }
  }
  if (side * side != int(a.weights.size()))
    throw Error("attention keys (" + std::to_string(a.weights.size()) +
                ") are not a square BEV grid");
  a.gridSide = side;
  return a;
}

void drawX0(ImDrawList& dl, const Rect& r, const BevView& v, const ModelRun& run, int step) {
  const auto& tr = run.plan.trace;
  if (step < 0 || step >= tr.numSteps || tr.x0.size() < size_t(tr.numSteps) * tr.numSamples * tr.numPoses * 3)
    return;
  const auto t = bevTransform(r, v.centreX, v.centreY, v.spanMetres);
  dl.PushClipRect(r.min(), r.max(), true);
  for (int k = 0; k < tr.numSamples; ++k) {
    const float* p = tr.x0At(step, k);
    Trajectory x0{std::vector<float>(p, p + size_t(tr.numPoses) * 3)};
    drawTrajectory(dl, t, x0, categoricalColor(k, 230), 1.5f, true, false, true);
  }
  dl.PopClipRect();
}

namespace {
BevView makeBev(const FigureOptions& o, const SceneVisual& s, const ModelRun& run) {
  return bevOf(s, run, shownStep(o, run.plan), o.bev, o.coloring, o.annotations);
}
}  // namespace

void drawFigure(ImDrawList& dl, const FigureOptions& o, const SceneVisual& s,
                const std::vector<ModelRun>& runs, ImTextureID cameraTexture) {
  const Style& st = o.style;
  dl.AddRectFilled({0, 0}, {float(o.width), float(o.height)}, st.background);
  const double aspect = s.camera.height > 0 ? double(s.camera.width) / s.camera.height : 4.0;
  const auto panels = layoutFigure(o, int(runs.size()), aspect);
  const float colW = float(o.width) / std::max<size_t>(runs.size(), 1);
  for (size_t c = 0; c < runs.size(); ++c)
    drawText(dl, st, {c * colW + 8, 4}, st.text, runs[c].name + "   scene " + s.token);
  for (const auto& p : panels) {
    const ModelRun& run = runs[size_t(p.column)];
    if (p.view == "bev") {
      const BevView bev = makeBev(o, s, run);
      // The labels after x̂₀, so the overlay never covers the legend or title (as on screen).
      drawBevContent(dl, p.rect, bev, st);
      if (o.showX0) drawX0(dl, p.rect, bev, run, shownStep(o, run.plan));
      drawBevLabels(dl, p.rect, bev, st);
    } else if (p.view == "cameras") {
      drawCameras(dl, p.rect,
                  camerasOf(s, run, shownStep(o, run.plan), cameraTexture, st, -1, o.showX0), st);
    } else if (p.view == "heatmap") {
      HeatmapView h;
      h.size = run.heatmapSize;
      h.predicted = run.plan.heatmap;
      h.target = run.targetHeatmap;
      h.focalLoss = run.focalLoss;
      if (h.size == 0) h.title = "BEV heatmap (this model has no heatmap branch)";
      drawHeatmap(dl, p.rect, h, st);
    } else if (p.view == "attention") {
      drawAttention(dl, p.rect, attentionOf(s, run, o.attention, makeBev(o, s, run)), st);
    } else if (p.view == "filmstrip") {
      FilmstripView f;
      f.trace = run.plan.trace;
      f.target = s.target;
      f.chosen = run.plan.chosen;
      f.showX0 = o.showX0;
      drawFilmstrip(dl, p.rect, f, st);
    }
  }
}

// ---- video -------------------------------------------------------------------------------------

struct VideoWriter::Impl {
  cv::VideoWriter writer;
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps)
    : m(std::make_unique<Impl>()), m_path(path), m_width(width), m_height(height) {
  // Temp name in the target's folder (rename stays atomic) that keeps the .mp4 extension: OpenCV
  // picks the container from it. The pid keeps two renders to one name apart.
  const std::filesystem::path p(path);
  m_tmp = (p.parent_path() / (".tmp_" + std::to_string(::getpid()) + "_" + p.filename().string())).string();
  if (!m->writer.open(m_tmp, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps,
                      cv::Size(width, height), true) ||
      !m->writer.isOpened()) {
    std::error_code ec;
    std::filesystem::remove(m_tmp, ec);
    throw InputError(path, "OpenCV cannot open an H.264 MP4 writer (avc1: FFmpeg with libx264) for " + m_tmp +
                               " (no FFmpeg with libx264, or the folder is not writable)");
  }
}

VideoWriter::~VideoWriter() {
  if (m->writer.isOpened()) m->writer.release();
  std::error_code ec;
  std::filesystem::remove(m_tmp, ec);  // an unfinished or unverified video never stays behind
}

void VideoWriter::add(const Image8& f) {
  if (f.width != m_width || f.height != m_height || f.channels != 3)
    throw Error("video frame is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                ", expected " + std::to_string(m_width) + "x" + std::to_string(m_height) + " RGB");
  cv::Mat rgb(f.height, f.width, CV_8UC3, const_cast<uint8_t*>(f.pixels.data())), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  m->writer.write(bgr);
  ++m_frames;
}

void VideoWriter::close() {
  m->writer.release();
  // cv::VideoWriter::write reports nothing (a full disk or a file size limit goes unnoticed), so the
  // finished temp file is read back: it must open, and hold every frame at the right size, before it
  // replaces anything. On failure the temp file goes and a previous video at m_path stays as it was.
  namespace fs = std::filesystem;
  auto fail = [&](const std::string& why) {
    std::error_code ec;
    fs::remove(m_tmp, ec);
    throw InputError(m_path, why + "; nothing was replaced");
  };
  if (m_frames == 0) fail("no frames to write");
  std::error_code ec;
  const auto bytes = fs::file_size(m_tmp, ec);
  if (ec || bytes == 0) fail("the video writer produced no data (disk full?)");
  int frames = 0;
  {
    cv::VideoCapture cap(m_tmp, cv::CAP_FFMPEG);
    if (!cap.isOpened()) fail("the written video cannot be read back (disk full or an encoder failure)");
    cv::Mat frame;
    while (cap.read(frame)) {
      if (frame.cols != m_width || frame.rows != m_height)
        fail("the written video has a " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
             " frame, expected " + std::to_string(m_width) + "x" + std::to_string(m_height));
      ++frames;
    }
  }
  if (frames != m_frames)
    fail("the written video reads back " + std::to_string(frames) + " of " + std::to_string(m_frames) +
         " frames (disk full or a file size limit?)");
  const int fd = ::open(m_tmp.c_str(), O_RDONLY);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  if (fd >= 0) ::close(fd);
  if (!synced) fail("cannot flush the video to disk");
  fs::rename(m_tmp, m_path, ec);
  if (ec) fail("cannot move the finished video into place: " + ec.message());
}

// ---- recipes -----------------------------------------------------------------------------------

Recipe recipeFromJson(const json& j, const std::string& file) {
  Recipe r;
  if (!j.is_object()) throw InputError(file, "a recipe must be a JSON object");
  static const std::vector<std::string> known = {
      "data",  "tokens",    "token", "worst", "checkpoints", "random_init", "init_seed",
      "views", "size",      "step",  "k",     "seed",        "steps",       "eta",
      "style", "attention", "out",   "video", "video_mode",  "fps",  "noise_scale"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(known.begin(), known.end(), it.key()) == known.end())
      throw InputError(file, "unknown field '" + it.key() + "'");
  try {
    r.data = j.value("data", "");
    if (j.contains("token")) r.tokens.push_back(j.at("token").get<std::string>());
    if (j.contains("tokens")) r.tokens = j.at("tokens").get<std::vector<std::string>>();
    if (j.contains("worst")) {
      const auto& w = j.at("worst");
      r.worstCsv = w.at("csv").get<std::string>();
      r.worstN = w.at("n").get<int>();
      r.worstColumn = w.value("column", "score");
    }
    if (j.contains("checkpoints"))
      r.checkpoints = j.at("checkpoints").get<std::vector<std::string>>();
    r.randomInit = j.value("random_init", "");
    r.initSeed = j.value("init_seed", uint64_t(0));
    if (j.contains("views")) r.figure.views = j.at("views").get<std::vector<std::string>>();
    if (j.contains("size")) {
      const auto sz = j.at("size").get<std::vector<int>>();
      if (sz.size() != 2) throw InputError(file, "size must be [width, height]");
      r.figure.width = sz[0];
      r.figure.height = sz[1];
    }
    r.figure.step = j.value("step", -1);
    r.k = j.value("k", 10);
    r.seed = j.value("seed", uint64_t(0));
    r.steps = j.value("steps", -1);
    r.eta = j.value("eta", -1.0);
    r.noiseScale = j.value("noise_scale", -1.0);
    if (!(r.noiseScale > 0) && r.noiseScale != -1.0)
      throw InputError(file, "noise_scale must be > 0 (or -1 for the model's), not " +
                                 std::to_string(r.noiseScale));
    if (j.contains("style")) {
      const auto& s = j.at("style");
      r.figure.coloring = parseSampleColoring(s.value("color_by", "sample"));
      r.figure.annotations = s.value("annotations", false);
      r.figure.style.sequential = parseColormap(s.value("colormap", "viridis"));
      r.figure.bev.span = s.value("bev_span", kDefaultBevCamera.span);
      r.figure.bev.centreX = s.value("bev_centre_x", kDefaultBevCamera.centreX);
      r.figure.bev.centreY = s.value("bev_centre_y", kDefaultBevCamera.centreY);
      r.figure.style.fontScale = s.value("font_scale", 1.0f);
      r.figure.showX0 = s.value("show_x0", false);
    }
    if (j.contains("attention")) {
      const auto& a = j.at("attention");
      AttentionSelection& at = r.figure.attention;
      at.module = a.value("module", at.module);
      at.layer = a.value("layer", 0);
      at.head = a.value("head", -1);
      at.query = a.value("query", 0);
      at.step = a.value("step", -1);
      at.rollout = a.value("rollout", false);
    }
    r.out = j.value("out", "");
    r.video = j.value("video", "");
    r.videoMode = j.value("video_mode", "steps");
    r.fps = j.value("fps", 4.0);
  } catch (const json::exception& e) {
    throw InputError(file, std::string("bad recipe field: ") + e.what());
  } catch (const td::engine::UsageError& e) {
    throw InputError(file, e.what());
  }
  if (r.videoMode != "steps" && r.videoMode != "scenes")
    throw InputError(file, "video_mode must be 'steps' or 'scenes', not '" + r.videoMode + "'");
  return r;
}

json recipeToJson(const Recipe& r) {
  json j;
  j["data"] = r.data;
  j["tokens"] = r.tokens;
  if (r.worstN > 0) j["worst"] = {{"csv", r.worstCsv}, {"n", r.worstN}, {"column", r.worstColumn}};
  j["checkpoints"] = r.checkpoints;
  if (!r.randomInit.empty()) j["random_init"] = r.randomInit, j["init_seed"] = r.initSeed;
  j["views"] = r.figure.views;
  j["size"] = {r.figure.width, r.figure.height};
  j["step"] = r.figure.step;
  j["k"] = r.k;
  j["seed"] = r.seed;
  j["steps"] = r.steps;
  j["eta"] = r.eta;
  j["noise_scale"] = r.noiseScale;
  const char* by[] = {"sample", "step", "score"};
  j["style"] = {{"color_by", by[int(r.figure.coloring)]},
                {"annotations", r.figure.annotations},
                {"colormap", colormapName(r.figure.style.sequential)},
                {"bev_span", r.figure.bev.span},
                {"bev_centre_x", r.figure.bev.centreX},
                {"bev_centre_y", r.figure.bev.centreY},
                {"font_scale", r.figure.style.fontScale},
                {"show_x0", r.figure.showX0}};
  const AttentionSelection& at = r.figure.attention;
  j["attention"] = {{"module", at.module}, {"layer", at.layer}, {"head", at.head},
                    {"query", at.query},   {"step", at.step},   {"rollout", at.rollout}};
  j["out"] = r.out;
  if (!r.video.empty()) j["video"] = r.video, j["video_mode"] = r.videoMode, j["fps"] = r.fps;
  return j;
}

std::vector<std::string> worstTokens(const std::string& path, const std::string& column, int n) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "cannot open the eval CSV");
  std::string line;
  if (!std::getline(in, line)) throw InputError(path, "empty CSV");
  auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::stringstream ss(l);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
      out.push_back(cell);
    }
    return out;
  };
  const auto head = split(line);
  const auto tokCol = std::find(head.begin(), head.end(), "token") - head.begin();
  const auto valCol = std::find(head.begin(), head.end(), column) - head.begin();
  if (tokCol == long(head.size())) throw InputError(path, "no 'token' column in the header");
  if (valCol == long(head.size()))
    throw InputError(path, "no '" + column + "' column in the header");
  std::vector<std::pair<double, std::string>> rows;
  int lineNo = 1;
  while (std::getline(in, line)) {
    ++lineNo;
    if (line.empty()) continue;
    const auto cells = split(line);
    if (long(cells.size()) <= std::max(tokCol, valCol))
      throw InputError(path, "line " + std::to_string(lineNo) + " is short");
    if (cells[size_t(tokCol)] == "average") continue;  // NAVSIM appends an average row
    try {
      rows.emplace_back(std::stod(cells[size_t(valCol)]), cells[size_t(tokCol)]);
    } catch (const std::exception&) {
      throw InputError(path,
                       "line " + std::to_string(lineNo) + ": '" + column + "' is not a number");
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (int i = 0; i < n && i < int(rows.size()); ++i) out.push_back(rows[size_t(i)].second);
  return out;
}

std::string batchPath(const std::string& out, const std::string& token, bool batch) {
  const auto pos = out.find("{token}");
  if (pos != std::string::npos) return out.substr(0, pos) + token + out.substr(pos + 7);
  if (!batch) return out;
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + "_" + token + p.extension().string())).string();
}

}  // namespace td::render::figure
