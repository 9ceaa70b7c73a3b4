// The studio's Session: the single owner of studio state (dataset, checkpoints, selection, denoising
// step, plans and their scores, what-if inputs per scene, view settings, errors). Panels read it
// (const: beginFrame is the only mutator, and it runs before any panel draws) and push typed
// commands (studio/commands.hpp), applied in order at the start of the next frame. Long work runs on
// the Worker; results come back as shared_ptr<const ...> values, so the UI thread never touches a
// tensor and never blocks. What the app must do for it (render an export) it collects in an outbox
// the app drains; the Session never calls back into the app.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "studio/commands.hpp"
#include "studio/scene_service.hpp"
#include "studio/view_state.hpp"
#include "studio/worker.hpp"

namespace td::engine::eval {
struct MetricCache;
}

namespace td::studio {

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

// The plan cache key: (checkpoint, scene, seed, K, steps, eta) plus the what-if overrides.
struct PlanKey {
  std::string model, token;
  PlanParams params;
  std::optional<WaypointEdit> edit;
  auto tie() const { return std::tie(model, token, params, edit); }
  bool operator<(const PlanKey& o) const { return tie() < o.tie(); }
};

struct PlanEntry {
  std::shared_ptr<const fig::ModelRun> run;  // with stepScores filled when the scene is scorable
  std::shared_ptr<const SampleScores> scores;
  double latencyMs = 0;  // wall time of the planner call (encode + denoise)
  std::string error;
};

// A loaded (or failed) checkpoint.
struct ModelSlot {
  std::string name;  // modelName(): "<run folder>/step <N>", or "random-init:<config>"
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

class Session {
 public:
  struct Options {
    std::string dataDir;
    std::vector<std::string> checkpoints;  // paths, or "random-init:<config>"
    std::vector<std::string> runs;         // training run folders or train.jsonl files
    PlanParams params;                     // the session's defaults (what-if overrides cleared)
    uint64_t initSeed = 0;
    ViewSettings view;
    std::vector<RecentFile> recent;  // from the settings file, most recent first
  };
  explicit Session(Options options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Frame start: runs finished jobs' completions, applies the queued commands in order (the queue
  // is empty afterwards), advances playback by `dt` seconds. Never blocks.
  void beginFrame(CommandQueue& commands, double dt);
  // One command at once (tests and the session's own start-up); same as queueing it alone.
  void apply(const Command& c);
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
  const std::shared_ptr<const LoadedScene>& scene() const { return m_scene; }
  const std::string& sceneError() const { return m_sceneError; }
  // The parameters the current scene is planned with: its what-if override, else the defaults.
  const PlanParams& params() const { return paramsFor(currentToken()); }
  const PlanParams& paramsFor(const std::string& token) const;
  // The session's defaults (every scene without an override, "Evaluate all", the settings file).
  const PlanParams& defaults() const { return m_defaults; }
  // The current scene's active what-if edits against the log and the defaults, for the banner
  // ("command left", "speed 5.0 m/s", "K 3", "dragged waypoint"); empty when it shows the log.
  std::vector<std::string> whatIfEdits() const;
  bool whatIfScopedToScene() const { return m_sceneParams.count(currentToken()) > 0; }
  const ViewSettings& view() const { return m_view; }
  // The current plan of model slot `m` (null while it is being computed).
  const PlanEntry* plan(int m) const;
  // The first model slot with a plan of the current scene (-1 if none).
  int firstPlanModel() const;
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
  // Datasets, checkpoints and runs opened (from the command line, File > Open or the settings file),
  // most recent first, at most kMaxRecent.
  const std::vector<RecentFile>& recent() const { return m_recent; }
  size_t cachedPlans() const { return m_cache.size(); }
  const ExportStatus& exportStatus() const { return m_exportStatus; }
  // A short line for the status bar and the panels while nothing can be shown: "loading DIR ...",
  // "planning ...", or "" when a plan is there; never "loading" after a failure.
  std::string waitingFor() const;

  // ---- app side (the outbox and what the export thread reports) ----
  // Export requests queued since the last call (the app renders them; an error it throws goes to
  // reportError) and whether the running export should be cancelled.
  std::vector<ExportRequest> takeExportRequests() { return std::exchange(m_exportOutbox, {}); }
  bool takeExportCancel() { return std::exchange(m_exportCancel, false); }
  void setExportStatus(const ExportStatus& st) {
    const std::string last = m_exportStatus.lastError;  // set by exportFinished, kept
    m_exportStatus = st;
    m_exportStatus.lastError = last;
  }
  // Each export that ended: error "" on success, "cancelled", or why it failed (shown as an error).
  void exportFinished(const std::string& path, const std::string& error);
  void reportError(const std::string& what);

 private:
  struct Apply;  // the std::visit visitor: one overload per command
  std::string currentToken() const;
  void openDataset(const std::string& dir);
  void loadModel(const std::string& source);
  void loadRun(const std::string& path);
  void selectScene(int index);
  void setParams(const PlanParams& p, bool allScenes);
  void requestPlans();
  void requestPlan(int m, const PlanKey& key);
  void startEval();
  std::string presetWanted() const;
  void advancePlayback(double dt);
  void remember(const std::string& kind, const std::string& path);

  Options m_options;
  Worker m_worker;
  std::vector<ModelSlot> m_models;
  std::vector<SceneRow> m_scenes;
  int m_sceneIndex = -1;
  std::shared_ptr<const LoadedScene> m_scene;
  std::string m_sceneError, m_datasetError;
  bool m_datasetLoading = false;
  std::map<std::string, std::shared_ptr<const LoadedScene>> m_sceneCache;
  PlanParams m_defaults;
  std::map<std::string, PlanParams> m_sceneParams;  // per-scene what-if overrides
  ViewSettings m_view;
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
  std::vector<ExportRequest> m_exportOutbox;
  std::vector<RecentFile> m_recent;
  bool m_exportCancel = false;
};

// Parses a trainer JSONL log (one JSON object per line: numeric fields become series keyed by name,
// x = "step"). Throws InputError naming the file and line.
TrainingRun parseTrainingLog(const std::string& text, const std::string& file);

}  // namespace td::studio
