// The studio core's scene / plan / scoring service (see scene_service.hpp).
#include "studio/scene_service.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "engine/core/error.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/eval/score_scene.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/train/heatmap_target.hpp"

namespace td::studio {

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

LoadedScene SceneSource::load(const std::string& token) const {
  long trainIndex = -1;
  for (size_t i = 0; i < m->train.size(); ++i)
    if (m->train.token(i) == token) trainIndex = long(i);
  const long evalIndex = m->eval.find(token);
  if (trainIndex < 0 || evalIndex < 0) throw Error("token '" + token + "' is not in " + m->dir);
  const data::SceneFeatures f = m->train.load(size_t(trainIndex));
  const data::Scene& scene = m->eval.scene(size_t(evalIndex));

  LoadedScene v;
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
  try {
    return eval::sceneMetricCache(scene);
  } catch (const td::engine::InputError& e) {
    throw Error("scene '" + scene.token + "' cannot be PDM-scored (" + e.what() + ")");
  }
}

std::vector<float> pdmScores(const eval::MetricCache& cache,
                             const std::vector<td::render::Trajectory>& trajectories,
                             const std::string& source) {
  std::vector<float> out;
  out.reserve(trajectories.size());
  for (size_t k = 0; k < trajectories.size(); ++k) {
    const td::render::Trajectory& t = trajectories[k];
    for (const auto& r : eval::scoreTrajectories(cache, t.poses.data(), 1, t.size(),
                                                 source + " sample " + std::to_string(k)))
      out.push_back(float(r.score));
  }
  return out;
}

double gaussianFocalLoss(const std::vector<float>& prob, const std::vector<float>& target,
                         double alpha, double gamma) {
  if (prob.size() != target.size())
    throw td::engine::Error("focal loss: prediction and target sizes differ");
  double sum = 0;
  int positives = 0;
  for (size_t i = 0; i < prob.size(); ++i) {
    const double p = std::clamp(double(prob[i]), 1e-4, 1.0 - 1e-4);
    const double y = target[i];
    if (y >= 1.0) {
      sum += std::pow(1 - p, alpha) * std::log(p);
      ++positives;
    } else {
      sum += std::pow(1 - y, gamma) * std::pow(p, alpha) * std::log(1 - p);
    }
  }
  return -sum / std::max(positives, 1);
}

fig::ModelRun runModel(const rt::Planner& planner, const std::string& name,
                       const LoadedScene& scene, const rt::PlanRequest& request) {
  fig::ModelRun run;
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

void scoreRun(fig::ModelRun& run, const eval::MetricCache& cache) {
  run.stepScores.clear();
  for (int s = 0; s <= run.plan.trace.numSteps; ++s)
    run.stepScores.push_back(
        pdmScores(cache, fig::layerAt(run.plan, s).samples, run.name + " step " + std::to_string(s)));
}

std::string randomInitConfig(const std::string& source) {
  const std::string prefix = "random-init:";
  return source.rfind(prefix, 0) == 0 ? source.substr(prefix.size()) : std::string();
}

std::string modelName(const std::string& source) {
  if (!randomInitConfig(source).empty()) return source;
  const std::filesystem::path p(source);
  std::string folder = p.parent_path().filename().string();
  if (folder.empty() || folder == ".") folder = std::filesystem::absolute(p).parent_path().filename().string();
  try {
    // Our own checkpoints carry the training step; the trainer writes last.ckpt and step_N.ckpt
    // into its run folder, so "last" alone would name every run the same.
    return folder + "/step " + std::to_string(rt::readCheckpointInfo(source).meta.step);
  } catch (const std::exception&) {
    return folder + "/" + p.stem().string();  // a Python state_dict, or a file that will not load
  }
}

LoadedModel loadModel(const std::string& source, uint64_t initSeed) {
  LoadedModel m;
  m.source = source;
  m.name = modelName(source);
  try {
    const std::string cfg = randomInitConfig(source);
    if (!cfg.empty())
      m.planner = rt::Planner::fromConfig(td::engine::model::loadModelConfig(cfg), initSeed);
    else
      m.planner = rt::Planner::load(source);
    m.preset = presetForModel(m.planner->config());
  } catch (const std::exception& e) {
    throw Error("checkpoint '" + source + "' does not load: " + e.what());
  }
  return m;
}

RecipePlanner::RecipePlanner(const fig::Recipe& r) : m_recipe(r) {
  fig::expandViews(r.figure.views);  // unknown views fail before any model loads
  if (r.data.empty()) throw Error("no dataset given (--data DIR)");
  if (r.out.empty() && r.video.empty())
    throw Error("no output given (--out fig.png or --video out.mp4)");
  if (r.checkpoints.empty() && r.randomInit.empty())
    throw Error("no model given (--ckpt FILE, repeatable, or --random-init CONFIG)");
  for (const auto& ck : r.checkpoints) m_models.push_back(loadModel(ck, 0));
  if (!r.randomInit.empty()) m_models.push_back(loadModel("random-init:" + r.randomInit, r.initSeed));
  const std::string preset = m_models.front().preset;
  for (const auto& m : m_models)
    if (m.preset != preset)
      throw Error("models '" + m_models.front().name + "' and '" + m.name +
                  "' need different sensor inputs");

  m_source = std::make_unique<SceneSource>(r.data, preset);
  m_tokens = r.tokens;
  if (r.worstN > 0) {
    const auto worst = fig::worstTokens(r.worstCsv, r.worstColumn, r.worstN);
    m_tokens.insert(m_tokens.end(), worst.begin(), worst.end());
  }
  if (m_tokens.empty()) throw Error("no scene given (--token T, --worst N --eval-csv FILE)");

  // Colouring by PDMS: every scene's scorer cache is built before any model runs or file is
  // written, so a scene that cannot be scored fails the whole call with one line naming it.
  m_pdm.resize(m_tokens.size());
  if (r.figure.coloring == td::render::SampleColoring::kScore) {
    for (size_t i = 0; i < m_tokens.size(); ++i) {
      try {
        m_pdm[i] = m_source->pdmCache(m_tokens[i]);
      } catch (const Error& e) {
        throw Error(std::string("colour by score (PDMS): ") + e.what());
      }
    }
  }
  const auto views = fig::expandViews(r.figure.views);
  m_request.k = r.k;
  m_request.steps = r.steps;
  m_request.eta = r.eta;
  m_request.noiseScale = r.noiseScale;
  m_request.seed = r.seed;
  m_request.captureAttention =
      std::find(views.begin(), views.end(), "attention") != views.end() ||
      std::find(views.begin(), views.end(), "bev+attention") != views.end();
}

RecipePlanner::Figure RecipePlanner::plan(size_t index) const {
  Figure f;
  f.scene = m_source->load(m_tokens.at(index));
  for (const auto& m : m_models) {
    f.runs.push_back(runModel(*m.planner, m.name, f.scene, m_request));
    if (m_pdm[index]) scoreRun(f.runs.back(), *m_pdm[index]);
  }
  return f;
}

}  // namespace td::studio
