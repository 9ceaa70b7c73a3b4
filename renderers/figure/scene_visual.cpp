// Gathers a scene and a model run into plain values for the views.
#include "renderers/figure/scene_visual.hpp"

#include <cmath>

#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/trajectory.hpp"
#include "engine/train/heatmap_target.hpp"
#include "renderers/views/heatmap_view.hpp"

namespace td::render::figure {

namespace data = td::engine::data;
namespace rt = td::engine::runtime;
namespace eval = td::engine::eval;
using td::engine::Error;

struct SceneSource::Impl {
  std::string dir;
  data::EvalSet eval;
  data::TrainingSet train;
};

SceneSource::SceneSource(const std::string& dataDir, const std::string& preset)
    : m(std::make_shared<Impl>(Impl{dataDir, data::EvalSet::open(dataDir, "all"),
                                    data::TrainingSet::open(dataDir, "all", preset)})) {}

const data::EvalSet& SceneSource::evalSet() const {
  return m->eval;
}

std::shared_ptr<const eval::MetricCache> SceneSource::pdmCache(const std::string& token) const {
  const long evalIndex = m->eval.find(token);
  if (evalIndex < 0) throw Error("token '" + token + "' is not in " + m->dir);
  return pdmCacheOf(m->eval.scene(size_t(evalIndex)));
}

std::vector<std::string> SceneSource::tokens() const {
  std::vector<std::string> out;
  for (size_t i = 0; i < m->train.size(); ++i) out.push_back(m->train.token(i));
  return out;
}

SceneVisual SceneSource::load(const std::string& token) const {
  long trainIndex = -1;
  for (size_t i = 0; i < m->train.size(); ++i)
    if (m->train.token(i) == token) trainIndex = long(i);
  const long evalIndex = m->eval.find(token);
  if (trainIndex < 0 || evalIndex < 0) throw Error("token '" + token + "' is not in " + m->dir);
  const data::SceneFeatures f = m->train.load(size_t(trainIndex));
  const data::Scene& scene = m->eval.scene(size_t(evalIndex));

  SceneVisual v;
  v.token = token;
  v.camera.width = f.camera.width;
  v.camera.height = f.camera.height;
  v.camera.channels = 3;
  v.camera.pixels = f.camera.rgb;
  v.calibration = scene.log->cameras;
  v.lidarBins = f.lidar.bins;
  v.lidarRange = float(f.lidar.range);
  v.lidar = f.lidar.data;
  for (int i = 0; i < data::kTargetPoses; ++i) {
    v.target.poses.insert(v.target.poses.end(),
                          {float(f.target[i].x), float(f.target[i].y), float(f.target[i].heading)});
    v.targetSpeeds.push_back(float(f.targetSpeeds[i]));
  }

  // Annotations of the current frame, moved into the ego frame; only what lies near the ego.
  const td::engine::Pose2 ego = scene.current().ego.pose;
  auto toEgo = [&](double gx, double gy) {
    const td::engine::Pose2 p = ego.relative(td::engine::Pose2(gx, gy, 0));
    return ImVec2(float(p.x), float(p.y));
  };
  auto nearEgo = [](ImVec2 p) { return std::fabs(p.x) < 80 && std::fabs(p.y) < 80; };
  for (const auto& a : scene.current().annotations.agents) {
    const td::engine::Pose2 p = ego.relative(a.pose);
    if (std::fabs(p.x) > 80 || std::fabs(p.y) > 80) continue;
    v.annotations.agents.push_back(
        {float(p.x), float(p.y), float(p.heading), float(a.length), float(a.width)});
  }
  for (const auto& lane : scene.log->map.lanes) {
    std::vector<ImVec2> pts;
    bool near = false;
    for (const auto& q : lane.centerline)
      pts.push_back(toEgo(q.x(), q.y())), near |= nearEgo(pts.back());
    if (near) v.annotations.lanes.push_back(std::move(pts));
  }
  for (const auto& poly : scene.log->map.drivable) {
    std::vector<ImVec2> pts;
    bool near = false;
    for (const auto& q : poly.polygon)
      pts.push_back(toEgo(q.x(), q.y())), near |= nearEgo(pts.back());
    if (near) v.annotations.drivable.push_back(std::move(pts));
  }

  v.input.camWidth = f.camera.width;
  v.input.camHeight = f.camera.height;
  v.input.cameraRgb = f.camera.rgb;
  v.input.lidarSize = f.lidar.bins;
  v.input.lidarBev = f.lidar.data;
  for (int i = 0; i < 8; ++i) v.input.status[size_t(i)] = f.status[size_t(i)];
  return v;
}

std::string presetForModel(const td::engine::model::ModelConfig& cfg) {
  for (const char* name : {"paper", "small", "tiny"}) {
    const auto p = data::sensorPreset(name);
    if (p.cameraWidth == cfg.camWidth && p.cameraHeight == cfg.camHeight &&
        p.lidarBins == cfg.lidarSize)
      return name;
  }
  throw Error("no sensor preset matches the model's inputs (camera " +
              std::to_string(cfg.camWidth) + "x" + std::to_string(cfg.camHeight) + ", LiDAR " +
              std::to_string(cfg.lidarSize) + ")");
}

std::shared_ptr<const eval::MetricCache> pdmCacheOf(const data::Scene& scene) {
  const std::string what = "scene '" + scene.token + "' cannot be PDM-scored";
  // Without lanes there is no route centreline and no drivable area: every sample would score 0
  // (DAC) and EP would have no reference, so refuse rather than draw a meaningless colour scale.
  if (scene.log->map.lanes.empty() || scene.log->map.drivable.empty())
    throw Error(what +
                ": it has no map annotations (lanes and drivable area; NAVSIM logs imported "
                "without a map have none)");
  try {
    return std::make_shared<const eval::MetricCache>(
        eval::buildMetricCache(eval::pdmSceneFromScene(scene)));
  } catch (const td::engine::InputError& e) {
    throw Error(what + " (" + e.what() + ")");
  }
}

std::vector<float> pdmScores(const eval::MetricCache& cache,
                             const std::vector<Trajectory>& trajectories,
                             const std::string& source) {
  std::vector<float> out;
  out.reserve(trajectories.size());
  for (size_t k = 0; k < trajectories.size(); ++k) {
    const Trajectory& t = trajectories[k];
    if (t.size() != eval::kNumTrajectoryPoses)
      throw Error(source + " sample " + std::to_string(k) + " has " + std::to_string(t.size()) +
                  " poses, the PDM score needs " + std::to_string(eval::kNumTrajectoryPoses));
    std::vector<td::engine::Pose2> poses;
    for (int i = 0; i < t.size(); ++i)
      poses.emplace_back(t.poses[3 * i], t.poses[3 * i + 1], t.poses[3 * i + 2]);
    out.push_back(
        float(eval::scoreTrajectory(cache, poses, source + " sample " + std::to_string(k)).score));
  }
  return out;
}

ModelRun runModel(const rt::Planner& planner, const std::string& name, const SceneVisual& scene,
                  const rt::PlanRequest& request) {
  ModelRun run;
  run.name = name;
  run.plan = planner.plan(scene.input, request);
  const auto& cfg = planner.config();
  if (run.plan.heatmapSize > 0) {
    run.heatmapSize = run.plan.heatmapSize;
    td::engine::train::BevGrid grid;
    grid.size = run.heatmapSize;
    grid.range = cfg.lidarRange;
    run.targetHeatmap = td::engine::train::gaussianHeatmap(scene.target.poses, scene.targetSpeeds,
                                                           grid, cfg.target);
    run.focalLoss = gaussianFocalLoss(run.plan.heatmap, run.targetHeatmap);
  }
  return run;
}

}  // namespace td::render::figure
