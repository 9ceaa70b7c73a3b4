// runEval: one planner over (a shard of) a split, scored scene by scene with the PDM score.
#include <chrono>
#include <cmath>
#include <optional>
#include <unordered_map>

#include "app/lib_eval.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/progress.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_closed.hpp"
#include "engine/eval/pdm_score.hpp"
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
  if (job.select != "chosen" && job.select != "oracle")
    throw UsageError("--select must be chosen or oracle, got '" + job.select + "'");
  const bool oracle = job.select == "oracle";
  if (oracle && kind != PlannerKind::Checkpoint) throw UsageError("--select oracle applies to --planner ckpt only");
  if (kind == PlannerKind::Checkpoint && (!job.planner || !job.request))
    throw engine::Error("runEval: a ckpt evaluation needs a planner and a request");
  const data::EvalSet set = data::EvalSet::open(job.dataDir, job.split);
  // The training-safe view decides which scenes have usable sensors (and loads them for ckpt).
  const data::TrainingSet sensors = data::TrainingSet::open(job.dataDir, job.split);
  std::unordered_map<std::string, size_t> sensorIndex;
  for (size_t i = 0; i < sensors.size(); ++i) sensorIndex[sensors.token(i)] = i;

  const size_t total = job.limit > 0 ? std::min(set.size(), job.limit) : set.size();
  std::vector<size_t> mine;
  for (size_t j = 0; j < total; ++j)
    if (job.shard.owns(j)) mine.push_back(j);

  EvalOutcome out;
  out.scenesInShard = mine.size();
  engine::ProgressBar bar(static_cast<int64_t>(mine.size()), "eval " + job.plannerName, job.progress);
  for (size_t j : mine) {
    const data::Scene& scene = set.scene(j);
    bar.advance(0, scene.token);
    const auto sit = sensorIndex.find(scene.token);
    if (sit == sensorIndex.end()) {
      ++out.skippedSensors;  // TrainingSet::open already warned with the file and problem
      bar.advance();
      continue;
    }
    std::optional<eval::MetricCache> cache;
    try {
      cache = eval::buildMetricCache(eval::pdmSceneFromScene(scene));
    } catch (const engine::InputError& e) {
      TD_WARN("scene " << scene.token << " cannot be scored, skipped: " << e.what());
      ++out.skippedInvalid;
      bar.advance();
      continue;
    }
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
        const auto features = sensors.tryLoad(sit->second);
        if (!features) {
          ++out.skippedSensors;
          bar.advance();
          continue;
        }
        engine::runtime::PlanRequest r = *job.request;
        r.seed = job.seed + j;
        const auto t0 = std::chrono::steady_clock::now();
        const engine::runtime::PlanResult plan = job.planner->plan(engine::runtime::planInputFrom(*features), r);
        out.planSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++out.plans;
        if (plan.numPoses != eval::kNumTrajectoryPoses)
          throw engine::Error("the model plans " + std::to_string(plan.numPoses) + " poses, the PDM score needs " +
                              std::to_string(eval::kNumTrajectoryPoses));
        auto samplePoses = [&](int k) {
          std::vector<Pose2> ps;
          const float* t = plan.trajectory(k);
          for (int p = 0; p < plan.numPoses; ++p) ps.emplace_back(t[3 * p], t[3 * p + 1], t[3 * p + 2]);
          return ps;
        };
        if (!oracle) {
          poses = samplePoses(plan.chosen);
          break;
        }
        // Best-of-K: score every sample, keep the best; record the spread of the K scores.
        double best = -1, sum = 0, sum2 = 0;
        for (int k = 0; k < plan.k; ++k) {
          auto ps = samplePoses(k);
          const double sc = eval::scoreTrajectory(*cache, ps, "sample").score;
          sum += sc, sum2 += sc * sc;
          if (sc > best) best = sc, poses = std::move(ps);
        }
        const double mean = sum / plan.k;
        out.sampleScoreStd.push_back(std::sqrt(std::max(0.0, sum2 / plan.k - mean * mean)));
        break;
      }
    }
    const eval::PdmResult r = eval::scoreTrajectory(*cache, poses, job.plannerName + " plan");
    EvalRow row;
    row.token = scene.token;
    row.logName = scene.log->name;
    row.scenarioType = scene.log->scenario.empty() ? "unknown" : scene.log->scenario;
    row.metrics = {r.noAtFaultCollision, r.drivableAreaCompliance, r.drivingDirectionCompliance,
                   r.timeToCollision,    r.egoProgress,            r.comfort,
                   r.score};
    out.rows.push_back(std::move(row));
    bar.advance();
  }
  bar.finish();
  return out;
}

}  // namespace td::app
