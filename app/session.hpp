// The studio's Session: the single owner of app state (dataset, checkpoints, selection, denoising
// step, plan cache, evaluation scores, errors). Panels read it (const) and push Intents; the app
// applies them at the start of the next frame. Long work runs on the Worker; results come back as
// shared_ptr<const ...> values, so the UI thread never touches a tensor and never blocks.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "app/worker.hpp"
#include "renderers/figure/scene_visual.hpp"

namespace td::engine::eval {
struct MetricCache;
}

namespace td::app {

namespace fig = td::render::figure;

// NAVSIM v1.1 sub-scores of one trajectory (engine/eval/pdm_score.hpp PdmResult, without states).
struct SubScores {
  double nc = 0, dac = 0, ddc = 0, ttc = 0, ep = 0, comfort = 0, score = 0;
};

// The K samples of one plan, each scored by the PDM scorer; `best` is the best-of-K oracle.
struct SampleScores {
  std::vector<SubScores> samples;
  int best = -1;
  std::string error;  // why the samples were not scored (e.g. a map-less scene)
};

// The sampling parameters a plan depends on (the what-if panel edits them).
struct PlanParams {
  int k = 10;
  int steps = -1;     // DDIM steps; -1: the model's default
  double eta = -1;    // -1: the model's default
  uint64_t seed = 0;
  int command = -1;   // driving command override 0..3 (left, forward, right, unknown); -1: logged
  double speed = -1;  // ego speed override in m/s; < 0: logged
  std::string precision = "fp32";  // fp32 or bf16 inference (PlanRequest::precision)
  auto tie() const { return std::tie(k, steps, eta, seed, command, speed, precision); }
  bool operator<(const PlanParams& o) const { return tie() < o.tie(); }
  bool operator==(const PlanParams& o) const { return tie() == o.tie(); }
};

// A waypoint dragged at denoising step `step` (trace entry) of `sample`: denoising resumes there.
struct WaypointEdit {
  int step = 0, sample = 0, pose = 0;
  float x = 0, y = 0;
  auto tie() const { return std::tie(step, sample, pose, x, y); }
  bool operator<(const WaypointEdit& o) const { return tie() < o.tie(); }
  bool operator==(const WaypointEdit& o) const { return tie() == o.tie(); }
};

// The plan cache key: (checkpoint, scene, seed, K, steps, eta) plus the what-if overrides.
struct PlanKey {
  std::string model, token;
  PlanParams params;
  std::optional<WaypointEdit> edit;
  auto tie() const { return std::tie(model, token, params, edit); }
  bool operator<(const PlanKey& o) const { return tie() < o.tie(); }
};

struct PlanEntry {
  std::shared_ptr<const fig::ModelRun> run;
  std::shared_ptr<const SampleScores> scores;
  double latencyMs = 0;  // wall time of the planner call (encode + denoise)
  std::string error;
};

// A loaded (or failed) checkpoint.
struct ModelSlot {
  std::string name;  // file stem, or "random-init:<config>"
  std::string source;  // the path or "random-init:<config>"
  std::shared_ptr<const td::engine::runtime::Planner> planner;
  std::string preset;  // sensor preset of its inputs
  std::string error;   // load failure or config mismatch; the slot then stays unusable
  bool loading = true;
  bool usable() const { return planner && error.empty(); }
};

// The chosen plan's scores of one scene under one checkpoint (the background eval).
struct SceneEval {
  bool done = false;
  SubScores scores;
  std::string error;
};

struct SceneRow {
  std::string token, log, scenario;
  std::vector<std::string> splits;  // train / val / test the scene belongs to
  std::vector<SceneEval> evals;     // per model slot
};

// One training run's JSONL log as series name -> (step, value) points.
struct TrainingRun {
  std::string path;
  std::map<std::string, std::vector<std::pair<double, double>>> series;
  std::string error;
};

// An export on the app's export thread (app/studio_export.hpp), as the Export panel shows it.
struct ExportStatus {
  bool running = false;    // one is rendering or waiting its turn
  std::string path;        // the one rendering
  int done = 0, total = 0;  // its frames rendered / to render
  size_t queued = 0;       // waiting behind it
  std::string lastError;   // of the last export that ended ("" when it succeeded)
};

// What the Export panel asks for: the views of the current scene as a PNG at the current step, or
// an MP4 of its denoising steps 0..S (as `trajdiff render --video --video-mode steps`).
struct ExportRequest {
  std::string path;
  std::vector<std::string> views;
  bool video = false;
  double fps = 4;
};

// Everything a panel may ask for; set by panels during a frame, applied at the start of the next.
struct Intents {
  std::optional<int> selectScene;  // index into Session::scenes()
  std::optional<int> sceneDelta;   // +-1: next / previous scene of the browser's visible order
  std::optional<int> setStep;      // trace entry 0..numSteps
  std::optional<int> stepDelta;
  bool togglePlay = false;
  std::optional<int> highlightSample;  // -1 clears
  std::optional<PlanParams> params;    // what-if: replan with these
  std::optional<std::pair<int, WaypointEdit>> resume;  // (model slot, edit)
  bool clearEdit = false;
  bool startEval = false, cancelEval = false, cancelAll = false;
  std::vector<std::string> loadCheckpoints;
  std::optional<std::string> openDataset;
  std::vector<std::string> loadRuns;
  std::optional<std::string> exportPng, exportVideo, saveRecipe;
  std::vector<std::string> exportViews;  // views for exportPng / exportVideo / saveRecipe (bev)
  double exportFps = 4;                  // of exportVideo
  bool cancelExport = false;
  bool toggleHelp = false, dismissErrors = false;
  std::optional<std::vector<int>> visibleOrder;  // the browser's filtered/sorted scene order
};

class Session {
 public:
  struct Options {
    std::string dataDir;
    std::vector<std::string> checkpoints;  // paths, or "random-init:<config>"
    std::vector<std::string> runs;         // training run folders or train.jsonl files
    PlanParams params;
    uint64_t initSeed = 0;
  };
  explicit Session(Options options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Frame start: runs finished jobs' completions, applies `in` (then clears it), advances playback
  // by `dt` seconds. Never blocks.
  void beginFrame(Intents& in, double dt);
  // Tests and scripted frames: wait until the worker is idle and every completion has run.
  bool settle(double timeoutSeconds = 60.0);

  // ---- read side (panels) ----
  const std::string& dataDir() const { return m_options.dataDir; }
  const std::vector<ModelSlot>& models() const { return m_models; }
  const std::vector<SceneRow>& scenes() const { return m_scenes; }
  int sceneIndex() const { return m_sceneIndex; }
  const SceneRow* currentRow() const {
    return m_sceneIndex >= 0 && m_sceneIndex < int(m_scenes.size()) ? &m_scenes[size_t(m_sceneIndex)]
                                                                   : nullptr;
  }
  // The loaded scene (null while loading or on error).
  const std::shared_ptr<const fig::SceneVisual>& scene() const { return m_scene; }
  const std::string& sceneError() const { return m_sceneError; }
  const PlanParams& params() const { return m_params; }
  // The current plan of model slot `m` (null entry while it is being computed).
  const PlanEntry* plan(int m) const;
  bool planPending(int m) const;
  const std::optional<WaypointEdit>& edit(int m) const;
  // The denoising step shown: trace entry 0..numSteps(); numSteps() is the final plan.
  int step() const { return m_step; }
  int numSteps() const;  // of the first available plan (0 when none)
  bool playing() const { return m_playing; }
  int highlightedSample() const { return m_highlight; }
  bool helpVisible() const { return m_help; }
  const std::vector<std::string>& errors() const { return m_errors; }
  const std::vector<TrainingRun>& trainingRuns() const { return m_runs; }
  const std::vector<int>& visibleOrder() const { return m_visibleOrder; }
  // Background eval: scenes scored / to score over all usable models.
  int evalDone() const { return m_evalDone; }
  int evalTotal() const { return m_evalTotal; }
  double lastPlanLatencyMs() const { return m_lastLatencyMs; }
  Worker::Status workerStatus() const { return m_worker.status(); }
  const std::vector<std::string>& exported() const { return m_exported; }
  size_t cachedPlans() const { return m_cache.size(); }

  // Export hooks the app fills in (rendering needs the GL side, which the session does not own):
  // start (throws Error when there is nothing to export) and cancel.
  std::function<void(const ExportRequest&)> exportHook;
  std::function<void()> exportCancelHook;
  const ExportStatus& exportStatus() const { return m_exportStatus; }
  // The app, at frame start: the export thread's state, and each export that ended (error "" on
  // success, "cancelled", or why it failed: shown as an error).
  void setExportStatus(const ExportStatus& st) {
    const std::string last = m_exportStatus.lastError;  // set by exportFinished, kept
    m_exportStatus = st;
    m_exportStatus.lastError = last;
  }
  void exportFinished(const std::string& path, const std::string& error);

  void reportError(const std::string& what);

 private:
  void openDataset(const std::string& dir);
  void loadModel(const std::string& source);
  void selectScene(int index);
  void requestPlans();
  void requestPlan(int m, const PlanKey& key);
  void startEval();
  void saveRecipe(const std::string& path, const std::vector<std::string>& views) const;
  std::string presetWanted() const;

  Options m_options;
  Worker m_worker;
  std::vector<ModelSlot> m_models;
  std::vector<SceneRow> m_scenes;
  std::shared_ptr<const fig::SceneSource> m_source;
  std::string m_sourcePreset;
  int m_sceneIndex = -1;
  std::shared_ptr<const fig::SceneVisual> m_scene;
  std::string m_sceneError;
  std::map<std::string, std::shared_ptr<const fig::SceneVisual>> m_sceneCache;
  PlanParams m_params;
  std::map<PlanKey, PlanEntry> m_cache;
  std::map<PlanKey, bool> m_inFlight;
  std::vector<std::optional<WaypointEdit>> m_edits;  // per model slot
  // Worker-side caches (only jobs touch them, one at a time).
  struct WorkerCaches;
  std::shared_ptr<WorkerCaches> m_workerCaches;
  int m_step = 0;
  bool m_stepAtEnd = true;  // follow the final step when a new plan arrives
  bool m_playing = false;
  double m_playClock = 0;
  int m_highlight = -1;
  bool m_help = false;
  std::vector<std::string> m_errors;
  std::vector<TrainingRun> m_runs;
  std::vector<int> m_visibleOrder;
  int m_evalDone = 0, m_evalTotal = 0;
  uint64_t m_datasetGeneration = 0;
  double m_lastLatencyMs = 0;
  std::vector<std::string> m_exported;
  ExportStatus m_exportStatus;
};

// "random-init:tiny" -> "tiny"; "" when `source` is a file path.
std::string randomInitConfig(const std::string& source);
// Parses a trainer JSONL log (one JSON object per line: numeric fields become series keyed by name,
// x = "step"). Throws InputError naming the file and line.
TrainingRun parseTrainingLog(const std::string& text, const std::string& file);

}  // namespace td::app
