// runEval: one planner over (a shard of) a split, scored scene by scene with the PDM score.
#include <chrono>
#include <map>
#include <cmath>
#include <optional>
#include <unordered_map>

#include <c10/util/Exception.h>

#include "app/lib_eval.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/progress.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_closed.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/score_scene.hpp"
#include "engine/eval/trajectory.hpp"
#include "engine/runtime/plan_input.hpp"
#include "engine/runtime/planner.hpp"

namespace td::app {
namespace eval = td::engine::eval;
namespace data = td::engine::data;
using engine::Pose2;
using engine::UsageError;

PlannerKind plannerKind(const std::string& name) {
  if (name == "expert") return PlannerKind::Expert;
  if (name == "constant-velocity") return PlannerKind::ConstantVelocity;
  if (name == "pdm-closed") return PlannerKind::PdmClosed;
  if (name == "ckpt") return PlannerKind::Checkpoint;
  throw UsageError("--planner must be expert, constant-velocity, pdm-closed or ckpt, got '" + name + "'");
}

EvalOutcome runEval(const EvalJob& job) {
  const PlannerKind kind = plannerKind(job.plannerName);
  if (job.select != Selection::Single && kind != PlannerKind::Checkpoint)
    throw UsageError(std::string("--select ") + selectionName(job.select) + " applies to --planner ckpt only");
  if (kind == PlannerKind::Checkpoint && (!job.planner || !job.request))
    throw engine::Error("runEval: a ckpt evaluation needs a planner and a request");
  if (job.sensors != SensorProbe::Recorded && kind != PlannerKind::Checkpoint)
    throw UsageError(std::string("--sensors ") + sensorProbeName(job.sensors) + " applies to --planner ckpt only");
  if (kind == PlannerKind::Checkpoint && job.select != Selection::Single && job.request->k < 2)
    throw UsageError(std::string("--select ") + selectionName(job.select) + " needs --k >= 2 samples");
  EvalOutcome out;
  std::vector<data::SkippedScene> unreadable;  // tokens of logs that cannot be read
  const data::EvalSet set = data::EvalSet::open(job.dataDir, job.split, job.strict ? nullptr : &unreadable);
  // The training-safe view decides which scenes have usable sensors (and loads them).
  std::vector<std::string> unreadableLogs;
  const data::TrainingSet sensors =
      data::TrainingSet::open(job.dataDir, job.split, "", job.strict ? nullptr : &unreadableLogs);
  std::unordered_map<std::string, size_t> sensorIndex;
  for (size_t i = 0; i < sensors.size(); ++i) sensorIndex[sensors.token(i)] = i;
  std::unordered_map<std::string, const data::SkippedScene*> dropped;
  for (const auto& d : sensors.droppedList()) dropped[d.token] = &d;
  if (job.shard.index == 0)
    for (const auto& u : unreadable) out.skipped.push_back({u.token, u.file, u.reason, false});

  const size_t total = job.limit > 0 ? std::min(set.size(), job.limit) : set.size();
  std::vector<size_t> mine;
  for (size_t j = 0; j < total; ++j)
    if (job.shard.owns(j)) mine.push_back(j);

  out.scenesInShard = mine.size();
  auto rowOf = [](const data::Scene& scene, const eval::PdmResult& r) {
    EvalRow row;
    row.token = scene.token;
    row.logName = scene.log->name;
    row.scenarioType = scene.log->scenario.empty() ? "unknown" : scene.log->scenario;
    row.metrics = {r.noAtFaultCollision, r.drivableAreaCompliance, r.drivingDirectionCompliance,
                   r.timeToCollision,    r.egoProgress,            r.comfort,
                   r.score};
    return row;
  };
  engine::ProgressBar bar(static_cast<int64_t>(mine.size()), "eval " + job.plannerName, job.progress);
  // A model whose trajectories the PDM score cannot take fails every scene: not a per-scene skip.
  struct ModelMismatch : engine::Error {
    using engine::Error::Error;
  };
  // --sensors other-log: the sensor index of the scene half the split away (in split order, so the same
  // for any --limit or --shard), or of the first scene after it that belongs to another log and has
  // usable sensors.
  if (job.sensors == SensorProbe::OtherLog) {
    // Checked before the loop: inside it, a throw would only skip each scene in turn.
    bool twoLogs = false;
    for (size_t k = 1; k < set.size() && !twoLogs; ++k) twoLogs = set.scene(k).log->name != set.scene(0).log->name;
    if (!twoLogs) throw UsageError("--sensors other-log needs scenes of at least two logs in split '" + job.split + "'");
  }
  auto otherLogSensors = [&](size_t j) -> size_t {
    const size_t n = set.size();
    for (size_t step = 0; step < n; ++step) {
      const size_t k = (j + n / 2 + step) % n;
      if (set.scene(k).log->name == set.scene(j).log->name) continue;
      const auto it = sensorIndex.find(set.scene(k).token);
      if (it != sensorIndex.end()) return it->second;
    }
    throw engine::Error("scene " + set.scene(j).token + ": no scene of another log has usable sensors");
  };
  for (size_t j : mine) {
    const data::Scene& scene = set.scene(j);
    bar.advance(0, scene.token);
    const std::string logFile = data::logJsonPath(job.dataDir, scene.log->name);
    auto skip = [&](const std::string& file, const std::string& reason, bool sensorProblem) {
      if (job.strict)
        throw engine::InputError(file, "scene " + scene.token + ": " + reason + " (--strict: evaluation stopped)");
      TD_WARN("scene " << scene.token << " skipped: " << file << ": " << reason);
      out.skipped.push_back({scene.token, file, reason, sensorProblem});
      if (sensorProblem)
        ++out.skippedSensors;
      else
        ++out.skippedInvalid;
      bar.advance();
    };
    const auto sit = sensorIndex.find(scene.token);
    if (sit == sensorIndex.end()) {
      const auto d = dropped.find(scene.token);
      if (d != dropped.end())
        skip(d->second->file, d->second->reason, true);
      else
        skip(logFile, "not among the scenes with usable sensors", true);
      continue;
    }
    // The scene's own failures (unreadable sensor bytes, scorer input, the planner) skip this scene only.
    bool sensorStage = true;
    try {
      data::SceneFeatures features = sensors.load(sit->second);
      if (kind == PlannerKind::Checkpoint && job.sensors == SensorProbe::Blank) {
        std::fill(features.camera.rgb.begin(), features.camera.rgb.end(), uint8_t(0));
        std::fill(features.lidar.data.begin(), features.lidar.data.end(), 0.0f);
      } else if (kind == PlannerKind::Checkpoint && job.sensors == SensorProbe::OtherLog) {
        const data::SceneFeatures other = sensors.load(otherLogSensors(j));
        features.camera = other.camera;
        features.lidar = other.lidar;
      }
      sensorStage = false;
      const std::shared_ptr<const eval::MetricCache> cache = eval::sceneMetricCache(scene);
      std::vector<Pose2> poses;
      switch (kind) {
        case PlannerKind::Expert:
          poses = eval::expertPoses(scene);
          break;
        case PlannerKind::ConstantVelocity:
          poses = eval::constantVelocityPoses(cache->ego);
          break;
        case PlannerKind::PdmClosed:
          poses = eval::posesFromStates(cache->ego, cache->pdmClosed.states);
          break;
        case PlannerKind::Checkpoint: {
          engine::runtime::PlanRequest r = *job.request;
          r.seed = sceneSeed(scene.token, job.seed);
          r.perSampleNoise = true;
          const auto t0 = std::chrono::steady_clock::now();
          const engine::runtime::PlanResult plan = job.planner->plan(engine::runtime::planInputFrom(features), r);
          out.planSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          ++out.plans;
          if (plan.numPoses != eval::kNumTrajectoryPoses)
            throw ModelMismatch("the model plans " + std::to_string(plan.numPoses) + " poses, the PDM score needs " +
                                std::to_string(eval::kNumTrajectoryPoses));
          if (plan.k == 1) {
            const auto sample0 = eval::posesFromFlat(plan.trajectory(0), plan.numPoses);
            const EvalRow row = rowOf(scene, eval::scoreTrajectory(*cache, sample0, job.plannerName + " plan"));
            out.bySelection["single"].push_back(row);
            out.rows.push_back(row);
            bar.advance();
            continue;
          }
          // K > 1: every sample scored; single = sample 0, medoid = PlanResult.chosen, oracle = the best
          // (the first of equal bests); the spread of the K scores is recorded.
          const std::vector<eval::PdmResult> scored = eval::scoreTrajectories(
              *cache, plan.trajectories.data(), plan.k, plan.numPoses, job.plannerName + " plan");
          double sum = 0, sum2 = 0;
          int best = 0;
          for (int k = 0; k < plan.k; ++k) {
            const double sc = scored[size_t(k)].score;
            sum += sc, sum2 += sc * sc;
            if (sc > scored[size_t(best)].score) best = k;
          }
          const double mean = sum / plan.k;
          out.sampleScoreStd.push_back(std::sqrt(std::max(0.0, sum2 / plan.k - mean * mean)));
          if (job.keepSamples)
            for (int k = 0; k < plan.k; ++k) out.sampleRows.push_back(rowOf(scene, scored[size_t(k)]));
          const std::map<Selection, int> pick{
              {Selection::Single, 0}, {Selection::Medoid, plan.chosen}, {Selection::Oracle, best}};
          for (const auto& [sel, k] : pick)
            out.bySelection[selectionName(sel)].push_back(rowOf(scene, scored[size_t(k)]));
          out.rows.push_back(rowOf(scene, scored[size_t(pick.at(job.select))]));
          bar.advance();
          continue;
        }
      }
      out.rows.push_back(rowOf(scene, eval::scoreTrajectory(*cache, poses, job.plannerName + " plan")));
      bar.advance();
    } catch (const ModelMismatch&) {
      throw;
    } catch (const engine::InputError& e) {
      // InputError's text starts with its file; keep only the problem for the reason column.
      const std::string what = e.what();
      const std::string prefix = e.file() + ": ";
      skip(e.file(), what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what, sensorStage);
    } catch (const c10::Error& e) {
      skip(logFile, std::string("planner failed: ") + e.what_without_backtrace(), false);
    } catch (const std::exception& e) {
      skip(logFile, std::string(sensorStage ? "" : "cannot be scored: ") + e.what(), sensorStage);
    }
  }
  bar.finish();
  return out;
}

std::vector<std::string> dropScenes(EvalOutcome& out,
                                    const std::function<bool(const std::string&)>& drop, int k) {
  auto filter = [&](std::vector<EvalRow>& rows) {
    std::vector<EvalRow> kept;
    for (EvalRow& r : rows)
      if (!drop(r.token)) kept.push_back(std::move(r));
    rows = std::move(kept);
  };
  std::vector<std::string> gone;
  for (const EvalRow& r : out.rows)
    if (drop(r.token)) gone.push_back(r.token);
  // The per-sample vectors follow the "single" rows scene by scene: filter them by its tokens first.
  const auto single = out.bySelection.find("single");
  if (single != out.bySelection.end()) {
    const std::vector<EvalRow>& scenes = single->second;
    const size_t per = size_t(std::max(k, 1));
    if (!out.sampleScoreStd.empty() && out.sampleScoreStd.size() != scenes.size())
      throw engine::Error("dropScenes: " + std::to_string(out.sampleScoreStd.size()) +
                          " sample spreads for " + std::to_string(scenes.size()) + " scenes");
    if (!out.sampleRows.empty() && out.sampleRows.size() != scenes.size() * per)
      throw engine::Error("dropScenes: " + std::to_string(out.sampleRows.size()) +
                          " sample rows for " + std::to_string(scenes.size()) + " scenes of " +
                          std::to_string(per) + " samples");
    std::vector<double> spreads;
    std::vector<EvalRow> samples;
    for (size_t i = 0; i < scenes.size(); ++i) {
      if (drop(scenes[i].token)) continue;
      if (!out.sampleScoreStd.empty()) spreads.push_back(out.sampleScoreStd[i]);
      if (!out.sampleRows.empty())
        for (size_t s = 0; s < per; ++s) samples.push_back(std::move(out.sampleRows[i * per + s]));
    }
    out.sampleScoreStd = std::move(spreads);
    out.sampleRows = std::move(samples);
  }
  filter(out.rows);
  for (auto& [name, rows] : out.bySelection) filter(rows);
  return gone;
}

}  // namespace td::app
