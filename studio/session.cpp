// The studio Session (see session.hpp): state changes on the UI thread, long work on the Worker.
#include "studio/session.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/data/dataset.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/score_scene.hpp"
#include "engine/model/config.hpp"

namespace td::studio {

namespace rt = td::engine::runtime;
namespace data = td::engine::data;
namespace ev = td::engine::eval;
using td::engine::Error;
using td::engine::InputError;

namespace {
constexpr double kPlayFps = 6.0;  // denoising steps per second while playing
constexpr size_t kSceneCacheSize = 64;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

TrainingRun parseTrainingLog(const std::string& text, const std::string& file) {
  TrainingRun run;
  run.path = file;
  size_t start = 0;
  int lineNo = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    ++lineNo;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(file, "line " + std::to_string(lineNo) + ": not JSON (" + e.what() + ")");
    }
    if (!j.is_object() || !j.contains("step") || !j["step"].is_number())
      throw InputError(file, "line " + std::to_string(lineNo) + ": no numeric \"step\"");
    const double step = j["step"].get<double>();
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "step" && it.value().is_number())
        run.series[it.key()].push_back({step, it.value().get<double>()});
  }
  return run;
}

// Caches only worker jobs touch (the worker runs one job at a time; the mutex guards the rare
// case of a job racing the session's destructor).
struct Session::WorkerCaches {
  std::mutex mutex;
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const SceneSource>> sources;
  std::map<std::string, std::shared_ptr<const ev::MetricCache>> metric;
  std::map<std::string, std::string> metricError;

  std::shared_ptr<const SceneSource> source(const std::string& dir, const std::string& preset) {
    std::lock_guard<std::mutex> lock(mutex);
    auto& s = sources[{dir, preset}];
    if (!s) s = std::make_shared<SceneSource>(dir, preset);
    return s;
  }
  // The scorer's per-scene cache; null with `error` set when the scene cannot be scored.
  std::shared_ptr<const ev::MetricCache> metricFor(const SceneSource& src,
                                                   const std::string& token, std::string& error) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (metric.count(token)) return metric[token];
      if (metricError.count(token)) {
        error = metricError[token];
        return nullptr;
      }
    }
    std::shared_ptr<const ev::MetricCache> mc;
    try {
      const long i = src.evalSet().find(token);
      if (i < 0) throw Error("token '" + token + "' has no evaluation scene");
      mc = ev::sceneMetricCache(src.evalSet().scene(size_t(i)));
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (mc)
      metric[token] = mc;
    else
      metricError[token] = error;
    return mc;
  }
};

namespace {
SubScores subScores(const ev::PdmResult& r) {
  return {r.noAtFaultCollision, r.drivableAreaCompliance, r.drivingDirectionCompliance,
          r.timeToCollision,    r.egoProgress,            r.comfort,
          r.score};
}

// The model input with the what-if overrides applied (Transfuser status: command one-hot, vx, vy).
rt::PlanInput withOverrides(const rt::PlanInput& in, const PlanParams& p) {
  rt::PlanInput out = in;
  if (p.command >= 0 && p.command < 4)
    for (int i = 0; i < 4; ++i) out.status[size_t(i)] = i == p.command ? 1.0f : 0.0f;
  if (p.speed >= 0) {
    out.status[4] = float(p.speed);
    out.status[5] = 0.0f;
  }
  return out;
}

rt::PlanRequest requestOf(const PlanParams& p, bool attention) {
  rt::PlanRequest r;
  r.k = p.k;
  r.steps = p.steps;
  r.eta = p.eta;
  r.noiseScale = p.noiseScale;
  r.seed = p.seed;
  r.precision = p.precision;
  r.captureAttention = attention;
  return r;
}
}  // namespace

Session::Session(Options options)
    : m_options(std::move(options)), m_workerCaches(std::make_shared<WorkerCaches>()) {
  m_defaults = m_options.params.logged();  // what-if inputs never start a session
  m_defaults.k = std::clamp(m_defaults.k, 1, kMaxSamples);
  m_view = m_options.view;
  m_recent = m_options.recent;
  for (const auto& c : m_options.checkpoints) loadModel(c);
  if (!m_options.dataDir.empty()) openDataset(m_options.dataDir);
  for (const auto& r : m_options.runs) loadRun(r);
}

Session::~Session() {
  m_worker.cancelAll();
}

void Session::reportError(const std::string& what) {
  TD_WARN("studio: " << what);
  m_errors.push_back(what);
  if (m_errors.size() > 20) m_errors.erase(m_errors.begin());
}

bool Session::settle(double timeoutSeconds) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const double left = timeoutSeconds - msSince(t0) / 1000.0;
    if (left <= 0) return false;
    const bool idle = m_worker.waitIdle(left);
    const int ran = m_worker.drain([this](const std::string& l, const std::string& e) {
      reportError(l + ": " + e);
    });
    if (idle && ran == 0 && m_worker.status().idle()) return true;
  }
}

std::string Session::presetWanted() const {
  for (const auto& m : m_models)
    if (m.usable()) return m.preset;
  return "";  // the dataset's own preset
}

void Session::loadModel(const std::string& source) {
  remember("checkpoint", source);
  const int slot = int(m_models.size());
  ModelSlot s;
  s.source = source;
  s.name = randomInitConfig(source).empty() ? std::filesystem::path(source).stem().string() : source;
  m_models.push_back(s);
  m_edits.emplace_back();
  for (auto& row : m_scenes) row.evals.resize(m_models.size());
  const uint64_t initSeed = m_options.initSeed;
  m_worker.submit("load " + s.name, "load", JobPriority::kInteractive,
                  [source, initSeed, slot, this](JobContext&) -> Completion {
                    LoadedModel loaded;
                    std::string error;
                    try {
                      loaded = studio::loadModel(source, initSeed);
                    } catch (const std::exception& e) {
                      error = e.what();
                    }
                    // Runs on the UI thread: `this` outlives every completion (drained by it).
                    return [this, slot, loaded, error] {
                      ModelSlot& m = m_models[size_t(slot)];
                      m.loading = false;
                      m.planner = loaded.planner;
                      m.preset = loaded.preset;
                      if (!loaded.name.empty()) m.name = loaded.name;
                      m.error = error;
                      if (m.error.empty()) {
                        const std::string want = presetWanted();
                        if (!want.empty() && want != m.preset)
                          m.error = "config mismatch: '" + m.name + "' takes " + m.preset +
                                    " inputs but the session runs " + want;
                      }
                      if (!m.error.empty()) {
                        reportError(m.error);
                        return;
                      }
                      requestPlans();
                      if (m_scene == nullptr && m_sceneIndex >= 0) selectScene(m_sceneIndex);
                    };
                  });
}

void Session::remember(const std::string& kind, const std::string& path) {
  if (path.empty() || !randomInitConfig(path).empty()) return;
  const RecentFile f{kind, path};
  m_recent.erase(std::remove(m_recent.begin(), m_recent.end(), f), m_recent.end());
  m_recent.insert(m_recent.begin(), f);
  if (m_recent.size() > kMaxRecent) m_recent.resize(kMaxRecent);
}

void Session::loadRun(const std::string& path) {
  remember("run", path);
  m_worker.submit("run " + path, "load", JobPriority::kInteractive,
                  [path, this](JobContext&) -> Completion {
                    TrainingRun run;
                    const std::string file =
                        std::filesystem::is_directory(path) ? path + "/train.jsonl" : path;
                    try {
                      run = parseTrainingLog(td::engine::readFile(file), file);
                    } catch (const std::exception& e) {
                      run.path = file;
                      run.error = e.what();
                    }
                    return [this, run] {
                      if (!run.error.empty()) reportError(run.error);
                      m_runs.push_back(run);
                    };
                  });
}

void Session::openDataset(const std::string& dir) {
  remember("dataset", dir);
  m_options.dataDir = dir;
  const uint64_t gen = ++m_datasetGeneration;
  m_worker.cancel("eval");
  m_worker.cancel("scene");
  m_worker.cancel("plan");
  m_inFlight.clear();
  m_scenes.clear();
  m_visibleOrder.clear();
  m_sceneIndex = -1;
  m_scene.reset();
  m_sceneCache.clear();
  m_sceneParams.clear();
  m_sceneError.clear();
  m_datasetError.clear();
  m_datasetLoading = true;
  m_evalDone = m_evalTotal = 0;
  m_worker.submit("open " + dir, "load", JobPriority::kInteractive,
                  [dir, gen, this](JobContext& ctx) -> Completion {
                    std::vector<SceneRow> rows;
                    std::string error;
                    try {
                      const data::EvalSet set = data::EvalSet::open(dir, "all");
                      std::map<std::string, std::vector<std::string>> splitsOf;
                      for (const char* split : data::kSplitNames) {
                        std::vector<std::string> toks;
                        try {
                          toks = data::readSplitFile(dir, split);
                        } catch (const std::exception&) {
                          continue;  // a dataset may lack a split file
                        }
                        for (const auto& t : toks) splitsOf[t].push_back(split);
                      }
                      for (size_t i = 0; i < set.size(); ++i) {
                        const auto& sc = set.scene(i);
                        SceneRow r;
                        r.token = sc.token;
                        r.log = sc.log->name;
                        r.scenario = sc.log->scenario.empty() ? "-" : sc.log->scenario;
                        r.splits = splitsOf[sc.token];
                        rows.push_back(std::move(r));
                        ctx.setProgress(double(i + 1) / double(set.size()));
                      }
                      if (rows.empty()) error = "dataset '" + dir + "' has no scenes";
                    } catch (const std::exception& e) {
                      error = std::string("dataset '") + dir + "' does not open: " + e.what();
                    }
                    return [this, gen, rows = std::move(rows), error]() mutable {
                      if (gen != m_datasetGeneration) return;
                      m_datasetLoading = false;
                      if (!error.empty()) {
                        m_datasetError = error;
                        reportError(error);
                        return;
                      }
                      m_scenes = std::move(rows);
                      for (auto& r : m_scenes) r.evals.resize(m_models.size());
                      m_visibleOrder.resize(m_scenes.size());
                      for (size_t i = 0; i < m_scenes.size(); ++i) m_visibleOrder[i] = int(i);
                      selectScene(0);
                    };
                  });
}

void Session::selectScene(int index) {
  if (m_scenes.empty()) return;
  index = std::clamp(index, 0, int(m_scenes.size()) - 1);
  const bool same = index == m_sceneIndex && m_scene;
  m_sceneIndex = index;
  if (same) return;
  m_highlight = -1;
  for (auto& e : m_edits) e.reset();
  m_stepAtEnd = true;
  m_sceneError.clear();
  m_worker.cancel("scene");
  m_worker.cancel("plan");
  m_inFlight.clear();
  const std::string token = m_scenes[size_t(index)].token;
  auto hit = m_sceneCache.find(token);
  if (hit != m_sceneCache.end()) {
    m_scene = hit->second;
    requestPlans();
    return;
  }
  m_scene.reset();
  if (presetWanted().empty()) {
    bool anyLoading = false;
    for (const auto& m : m_models) anyLoading |= m.loading;
    if (anyLoading) return;  // the scene loads when a model has told us its input preset
  }
  const std::string dir = m_options.dataDir, preset = presetWanted();
  auto caches = m_workerCaches;
  m_worker.submit("scene " + token, "scene", JobPriority::kInteractive,
                  [dir, preset, token, caches, this](JobContext&) -> Completion {
                    std::shared_ptr<const LoadedScene> visual;
                    std::string error;
                    try {
                      visual = std::make_shared<const LoadedScene>(
                          caches->source(dir, preset)->load(token));
                    } catch (const std::exception& e) {
                      error = "scene " + token + ": " + e.what();
                    }
                    return [this, token, visual, error] {
                      const SceneRow* row = currentRow();
                      if (!row || row->token != token) return;
                      if (!error.empty()) {
                        m_sceneError = error;
                        reportError(error);
                        return;
                      }
                      if (m_sceneCache.size() >= kSceneCacheSize) m_sceneCache.clear();
                      m_sceneCache[token] = visual;
                      m_scene = visual;
                      requestPlans();
                    };
                  });
}

const PlanEntry* Session::plan(int m) const {
  if (!m_scene || m < 0 || m >= int(m_models.size()) || !m_models[size_t(m)].usable())
    return nullptr;
  const PlanKey key{m_models[size_t(m)].source, m_scene->token, params(), m_edits[size_t(m)]};
  auto it = m_cache.find(key);
  return it == m_cache.end() ? nullptr : &it->second;
}

int Session::firstPlanModel() const {
  for (int m = 0; m < int(m_models.size()); ++m)
    if (const PlanEntry* p = plan(m); p && p->run) return m;
  return -1;
}

std::string Session::currentToken() const {
  const SceneRow* row = currentRow();
  return row ? row->token : std::string();
}

const PlanParams& Session::paramsFor(const std::string& token) const {
  auto it = m_sceneParams.find(token);
  return it == m_sceneParams.end() ? m_defaults : it->second;
}

std::vector<std::string> Session::whatIfEdits() const {
  std::vector<std::string> out;
  const PlanParams& p = params();
  auto fmt = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", v);
    return std::string(b);
  };
  if (p.command >= 0) out.push_back(std::string("command ") + commandName(p.command));
  if (p.speed >= 0) out.push_back("speed " + fmt(p.speed) + " m/s");
  if (whatIfScopedToScene()) {
    const PlanParams& d = m_defaults;
    if (p.k != d.k) out.push_back("K " + std::to_string(p.k));
    if (p.seed != d.seed) out.push_back("seed " + std::to_string(p.seed));
    if (p.steps != d.steps) out.push_back("steps " + std::to_string(p.steps));
    if (p.eta != d.eta) out.push_back("eta " + fmt(p.eta));
    if (p.noiseScale != d.noiseScale) out.push_back("temperature " + fmt(p.noiseScale));
    if (p.precision != d.precision) out.push_back(p.precision);
  }
  for (const auto& e : m_edits)
    if (e) {
      out.push_back("dragged waypoint");
      break;
    }
  return out;
}

std::string Session::waitingFor() const {
  if (!m_datasetError.empty()) return "";  // the error banner says why
  if (m_options.dataDir.empty()) return "no dataset: File > Open dataset";
  if (m_datasetLoading) return "loading " + m_options.dataDir + " ...";
  if (!m_sceneError.empty()) return "";
  bool anyUsable = false, anyLoading = false;
  for (const auto& m : m_models) anyUsable |= m.usable(), anyLoading |= m.loading;
  if (!anyUsable) return anyLoading ? "loading checkpoint ..." : "no usable checkpoint: File > Open checkpoint";
  if (!m_scene) return "loading scene ...";
  for (int m = 0; m < int(m_models.size()); ++m)
    if (const PlanEntry* p = plan(m); p && p->run) return "";
  for (int m = 0; m < int(m_models.size()); ++m)
    if (const PlanEntry* p = plan(m); p && !p->error.empty()) return "";
  return "planning ...";
}

const std::optional<WaypointEdit>& Session::edit(int m) const {
  static const std::optional<WaypointEdit> kNone;
  return m >= 0 && m < int(m_edits.size()) ? m_edits[size_t(m)] : kNone;
}

int Session::numSteps() const {
  for (int m = 0; m < int(m_models.size()); ++m)
    if (const PlanEntry* p = plan(m); p && p->run) return p->run->plan.trace.numSteps;
  return 0;
}

void Session::requestPlans() {
  if (!m_scene) return;
  for (int m = 0; m < int(m_models.size()); ++m) {
    if (!m_models[size_t(m)].usable()) continue;
    const PlanKey key{m_models[size_t(m)].source, m_scene->token, params(), m_edits[size_t(m)]};
    if (m_cache.count(key) || m_inFlight.count(key)) continue;
    requestPlan(m, key);
  }
}

void Session::requestPlan(int m, const PlanKey& key) {
  auto planner = m_models[size_t(m)].planner;
  auto scene = m_scene;
  auto caches = m_workerCaches;
  const std::string dir = m_options.dataDir, preset = m_models[size_t(m)].preset;
  const std::string name = m_models[size_t(m)].name;
  rt::PlanRequest req = requestOf(key.params, true);
  // A resumed plan starts from the base plan's x_t at the edited step with one waypoint moved.
  std::shared_ptr<const fig::ModelRun> base;
  if (key.edit) {
    PlanKey baseKey = key;
    baseKey.edit.reset();
    auto it = m_cache.find(baseKey);
    if (it == m_cache.end() || !it->second.run) return;  // nothing to resume from yet
    base = it->second.run;
    const auto& tr = base->plan.trace;
    const WaypointEdit& e = *key.edit;
    if (e.step < 0 || e.step >= tr.numSteps || e.sample < 0 || e.sample >= tr.numSamples ||
        e.pose < 0 || e.pose >= tr.numPoses) {
      reportError("resume: step/sample/waypoint out of range");
      return;
    }
    const float* xt = tr.xtAt(e.step, 0);
    req.initialXt.assign(xt, xt + size_t(tr.numSamples) * tr.numPoses * 3);
    float* p = req.initialXt.data() + (size_t(e.sample) * tr.numPoses + e.pose) * 3;
    p[0] = e.x;
    p[1] = e.y;
    req.startStep = e.step;
  }
  m_inFlight[key] = true;
  m_worker.submit(
      "plan " + name + " " + key.token, "plan", JobPriority::kInteractive,
      [=](JobContext& ctx) -> Completion {
        PlanEntry entry;
        try {
          LoadedScene input = *scene;
          input.input = withOverrides(scene->input, key.params);
          const auto t0 = std::chrono::steady_clock::now();
          fig::ModelRun run = runModel(*planner, name, input, req);
          entry.latencyMs = msSince(t0);
          if (base) {  // splice: the base trace up to the edit, then the resumed steps
            auto& tr = run.plan.trace;
            const auto& bt = base->plan.trace;
            const size_t per = size_t(bt.numSamples) * bt.numPoses * 3;
            const int s0 = key.edit->step;
            std::vector<float> xt(bt.xt.begin(), bt.xt.begin() + long(s0 * per));
            xt.insert(xt.end(), tr.xt.begin(), tr.xt.end());
            std::vector<float> x0(bt.x0.begin(), bt.x0.begin() + long(s0 * per));
            x0.insert(x0.end(), tr.x0.begin(), tr.x0.end());
            std::vector<int> ts(bt.timesteps.begin(), bt.timesteps.begin() + s0);
            ts.insert(ts.end(), tr.timesteps.begin(), tr.timesteps.end());
            tr.xt = std::move(xt), tr.x0 = std::move(x0), tr.timesteps = std::move(ts);
            tr.numSteps = bt.numSteps;
          }
          if (ctx.cancelled()) return nullptr;
          auto scores = std::make_shared<SampleScores>();
          if (run.plan.numPoses != data::kTargetPoses) {
            scores->error = "the model plans " + std::to_string(run.plan.numPoses) +
                            " poses; the scorer takes " + std::to_string(data::kTargetPoses);
          } else {
            auto source = caches->source(dir, preset);
            std::string err;
            auto mc = caches->metricFor(*source, key.token, err);
            if (!mc) {
              scores->error = err;
            } else {
              const auto all = ev::scoreTrajectories(*mc, run.plan.trajectories.data(), run.plan.k,
                                                     run.plan.numPoses, "plan");
              for (int i = 0; i < run.plan.k; ++i) {
                scores->samples.push_back(subScores(all[size_t(i)]));
                if (scores->best < 0 ||
                    scores->samples.back().score > scores->samples[size_t(scores->best)].score)
                  scores->best = i;
              }
              // Every step's samples too: colouring by score is then real at any step.
              scoreRun(run, *mc);
            }
          }
          run.scoreError = scores->error;
          entry.run = std::make_shared<const fig::ModelRun>(std::move(run));
          entry.scores = scores;
        } catch (const std::exception& e) {
          entry.error = "plan " + name + " on " + key.token + ": " + e.what();
        }
        return [this, key, entry] {
          m_inFlight.erase(key);
          m_cache[key] = entry;
          if (!entry.error.empty()) reportError(entry.error);
          if (entry.run) {
            m_lastLatencyMs = entry.latencyMs;
            if (m_stepAtEnd || m_step > entry.run->plan.trace.numSteps)
              m_step = entry.run->plan.trace.numSteps;
          }
        };
      });
}

void Session::startEval() {
  m_worker.cancel("eval");
  m_evalDone = 0;
  m_evalTotal = 0;
  auto caches = m_workerCaches;
  const std::string dir = m_options.dataDir;
  const PlanParams params = m_defaults;
  const uint64_t gen = m_datasetGeneration;
  for (int m = 0; m < int(m_models.size()); ++m) {
    const ModelSlot& slot = m_models[size_t(m)];
    if (!slot.usable()) continue;
    auto planner = slot.planner;
    const std::string preset = slot.preset, name = slot.name;
    for (int r = 0; r < int(m_scenes.size()); ++r) {
      const std::string token = m_scenes[size_t(r)].token;
      ++m_evalTotal;
      m_worker.submit(
          "eval " + name, "eval", JobPriority::kBackground,
          [=](JobContext&) -> Completion {
            SceneEval res;
            try {
              auto source = caches->source(dir, preset);
              LoadedScene visual = source->load(token);
              visual.input = withOverrides(visual.input, params);
              const auto plan = planner->plan(visual.input, requestOf(params, false));
              std::string err;
              auto mc = caches->metricFor(*source, token, err);
              if (!mc) throw Error(err);
              if (plan.numPoses != data::kTargetPoses) throw Error("plan is not 8 poses");
              res.scores = subScores(
                  ev::scoreTrajectories(*mc, plan.trajectory(plan.chosen), 1, plan.numPoses, token)
                      .front());
            } catch (const std::exception& e) {
              res.error = e.what();
            }
            res.done = true;
            return [this, gen, m, r, token, res] {
              if (gen != m_datasetGeneration || r >= int(m_scenes.size()) ||
                  m_scenes[size_t(r)].token != token)
                return;
              m_scenes[size_t(r)].evals.resize(m_models.size());
              m_scenes[size_t(r)].evals[size_t(m)] = res;
              ++m_evalDone;
            };
          });
    }
  }
}

void Session::exportFinished(const std::string& path, const std::string& error) {
  m_exportStatus.lastError = error;
  if (error.empty())
    m_exported.push_back(path);
  else if (error != "cancelled")
    reportError("export " + path + ": " + error);
}

void Session::setParams(const PlanParams& in, bool allScenes) {
  PlanParams p = in;
  p.k = std::clamp(p.k, 1, kMaxSamples);
  if (p.steps == 0 || p.steps < -1) p.steps = -1;
  const std::string token = currentToken();
  if (allScenes) {
    m_defaults = p;
    m_sceneParams.clear();
  } else if (!token.empty()) {
    if (p == m_defaults)
      m_sceneParams.erase(token);
    else
      m_sceneParams[token] = p;
  }
  for (auto& e : m_edits) e.reset();
  m_stepAtEnd = true;
  m_highlight = -1;
  requestPlans();
}

// One overload per command; Session::apply visits it. Each changes one piece of state.
struct Session::Apply {
  Session& s;
  void operator()(const cmd::SelectScene& c) { s.selectScene(c.index); }
  void operator()(const cmd::StepScene& c) {
    if (s.m_visibleOrder.empty()) return;
    auto it = std::find(s.m_visibleOrder.begin(), s.m_visibleOrder.end(), s.m_sceneIndex);
    int pos = it == s.m_visibleOrder.end() ? 0 : int(it - s.m_visibleOrder.begin()) + c.delta;
    pos = std::clamp(pos, 0, int(s.m_visibleOrder.size()) - 1);
    s.selectScene(s.m_visibleOrder[size_t(pos)]);
  }
  void operator()(const cmd::SetVisibleOrder& c) { s.m_visibleOrder = c.order; }
  void operator()(const cmd::SetStep& c) {
    const int n = s.numSteps();
    s.m_step = std::clamp(c.step, 0, n);
    s.m_stepAtEnd = s.m_step == n;
  }
  void operator()(const cmd::StepBy& c) { (*this)(cmd::SetStep{s.m_step + c.delta}); }
  void operator()(const cmd::TogglePlay&) {
    s.m_playing = !s.m_playing;
    s.m_playClock = 0;
  }
  void operator()(const cmd::Highlight& c) { s.m_highlight = c.sample; }
  void operator()(const cmd::SetParams& c) {
    if (c.params != s.params() || c.allScenes) s.setParams(c.params, c.allScenes);
  }
  void operator()(const cmd::ResetToLogged& c) {
    for (auto& e : s.m_edits) e.reset();
    if (c.allScenes) {
      s.m_sceneParams.clear();
      s.setParams(s.m_defaults.logged(), true);
    } else {
      s.setParams(s.params().logged(), false);
    }
  }
  void operator()(const cmd::Resume& c) {
    const int m = c.model;
    if (m < 0 || m >= int(s.m_models.size()) || !s.m_models[size_t(m)].usable() || !s.m_scene)
      return;
    s.m_edits[size_t(m)] = c.edit;
    const PlanKey key{s.m_models[size_t(m)].source, s.m_scene->token, s.params(),
                      s.m_edits[size_t(m)]};
    if (!s.m_cache.count(key) && !s.m_inFlight.count(key)) s.requestPlan(m, key);
  }
  void operator()(const cmd::ClearEdit&) {
    for (auto& e : s.m_edits) e.reset();
  }
  void operator()(const cmd::StartEval&) { s.startEval(); }
  void operator()(const cmd::CancelEval&) {
    s.m_worker.cancel("eval");
    s.m_evalTotal = s.m_evalDone;
  }
  void operator()(const cmd::CancelAll&) {
    s.m_worker.cancelAll();
    s.m_inFlight.clear();
    s.m_evalTotal = s.m_evalDone;
  }
  void operator()(const cmd::OpenDataset& c) { s.openDataset(c.dir); }
  void operator()(const cmd::LoadCheckpoint& c) { s.loadModel(c.source); }
  void operator()(const cmd::LoadRun& c) { s.loadRun(c.path); }
  void operator()(const cmd::SetBevCamera& c) {
    s.m_view.bev = c.camera;
    s.m_view.bev.span = std::clamp(c.camera.span, 4.0f, 400.0f);
  }
  void operator()(const cmd::SetColoring& c) { s.m_view.coloring = c.coloring; }
  void operator()(const cmd::SetAnnotations& c) { s.m_view.annotations = c.show; }
  void operator()(const cmd::SetAttention& c) { s.m_view.attention = c.selection; }
  void operator()(const cmd::SetShowX0& c) { s.m_view.showX0 = c.show; }
  void operator()(const cmd::Export& c) {
    if (!s.m_scene) throw Error("export: no scene loaded");
    if (s.firstPlanModel() < 0) throw Error("export: no plan to export yet");
    s.m_exportOutbox.push_back(c.request);
  }
  void operator()(const cmd::CancelExport&) { s.m_exportCancel = true; }
  void operator()(const cmd::ToggleHelp&) { s.m_help = !s.m_help; }
  void operator()(const cmd::DismissErrors&) { s.m_errors.clear(); }
};

void Session::apply(const Command& c) {
  try {
    std::visit(Apply{*this}, c);
  } catch (const std::exception& e) {
    reportError(e.what());
  }
}

void Session::advancePlayback(double dt) {
  if (!m_playing) return;
  const int n = numSteps();
  m_playClock += dt;
  while (n > 0 && m_playClock >= 1.0 / kPlayFps) {
    m_playClock -= 1.0 / kPlayFps;
    m_step = m_step >= n ? 0 : m_step + 1;
  }
  m_stepAtEnd = m_step == n;
}

void Session::beginFrame(CommandQueue& commands, double dt) {
  m_worker.drain(
      [this](const std::string& label, const std::string& e) { reportError(label + ": " + e); });
  for (const Command& c : commands.take()) apply(c);
  advancePlayback(dt);
}

}  // namespace td::studio
