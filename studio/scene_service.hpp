// The studio core's scene / plan / scoring service: opens a dataset for viewing, loads a scene into
// the figure view model plus its model input, loads checkpoints (named by run folder and step),
// runs the planner and PDM-scores what it planned (engine/eval/score_scene.hpp). Used by the
// Session (interactive) and by `trajdiff render` (recipes). No GL, no ImGui calls.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/runtime/planner.hpp"
#include "renderers/figure/figure.hpp"

namespace td::studio {

namespace fig = td::render::figure;

// What the views draw of a scene plus what the model reads (training-safe features only).
struct LoadedScene : fig::SceneVisual {
  td::engine::runtime::PlanInput input;
};

// One dataset opened for viewing: the evaluation side (annotations) and the training-safe features.
class SceneSource {
 public:
  // Throws InputError naming `dataDir` when it is not a dataset.
  SceneSource(const std::string& dataDir, const std::string& preset);
  // Throws Error("token 'T' is not in DIR") for an unknown token.
  LoadedScene load(const std::string& token) const;
  const td::engine::data::EvalSet& evalSet() const;
  // The PDM scorer's cache of a scene (see pdmCacheOf); throws Error naming the token.
  std::shared_ptr<const td::engine::eval::MetricCache> pdmCache(const std::string& token) const;
  std::vector<std::string> tokens() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> m;
};

// The sensor preset whose camera and LiDAR sizes match a model (paper / small / tiny); throws
// Error.
std::string presetForModel(const td::engine::model::ModelConfig& cfg);

// The scorer's cache of a scene (engine/eval/score_scene.hpp sceneMetricCache); a scene without
// map annotations, or one the scorer refuses, throws Error with one line naming the token.
std::shared_ptr<const td::engine::eval::MetricCache> pdmCacheOf(
    const td::engine::data::Scene& scene);

// NAVSIM PDM score in [0, 1] of each trajectory (8 ego-frame poses at 0.5 ... 4.0 s) against the
// scene's cache. `source` names the trajectories in errors; throws Error on another pose count.
std::vector<float> pdmScores(const td::engine::eval::MetricCache& cache,
                             const std::vector<td::render::Trajectory>& trajectories,
                             const std::string& source);

// Paper Eq. 12 (CornerNet's Gaussian focal loss, α = 2, γ = 4) on probabilities p =
// sigmoid(logits): -1/N Σ [ (1-p)^α log p            where y = 1
//          (1-y)^γ p^α log(1-p)     otherwise ],  N = number of cells with y = 1 (at least 1),
// p clamped to [1e-4, 1 - 1e-4] as engine/train/losses.hpp does.
double gaussianFocalLoss(const std::vector<float>& prob, const std::vector<float>& target,
                         double alpha = 2.0, double gamma = 4.0);

// Plans `scene` (with `input` as the model input) and adds the Gaussian target heatmap and focal
// loss; no scores.
fig::ModelRun runModel(const td::engine::runtime::Planner& planner, const std::string& name,
                       const LoadedScene& scene, const td::engine::runtime::PlanRequest& request);
// Fills run.stepScores: the PDM score of every sample at every trace entry (fig::layerAt), so a
// figure coloured by score shows the real score at any step.
void scoreRun(fig::ModelRun& run, const td::engine::eval::MetricCache& cache);

// A checkpoint or a random-init model: "random-init:<config>" or a checkpoint path.
struct LoadedModel {
  std::string name;    // modelName(source)
  std::string source;  // as given
  std::shared_ptr<const td::engine::runtime::Planner> planner;
  std::string preset;  // its sensor preset (presetForModel)
};
// "random-init:tiny" -> "tiny"; "" when `source` is a file path.
std::string randomInitConfig(const std::string& source);
// How a checkpoint is named in the studio and in figures: "<run folder>/step <N>" when the file is
// one a trainer run wrote (the step from its metadata, or a step_N / ckpt_N file name), else
// "<parent>/<file stem>"; "random-init:<config>" as is.
std::string modelName(const std::string& source);
// Loads `source` (random-init models from `initSeed`). Throws Error("checkpoint 'P' does not load:
// ...") on failure.
LoadedModel loadModel(const std::string& source, uint64_t initSeed);

// The planning half of a figure recipe: loads its models (all with one sensor preset) and scenes,
// then plans (and, when colouring by score, scores) one scene at a time. Throws Error with one
// clear line on bad input (no data, no model, unknown view, a scene that cannot be scored).
class RecipePlanner {
 public:
  explicit RecipePlanner(const fig::Recipe& recipe);
  const std::vector<std::string>& tokens() const { return m_tokens; }
  struct Figure {
    LoadedScene scene;
    std::vector<fig::ModelRun> runs;
  };
  Figure plan(size_t index) const;

 private:
  fig::Recipe m_recipe;
  std::vector<LoadedModel> m_models;
  std::unique_ptr<SceneSource> m_source;
  std::vector<std::string> m_tokens;
  std::vector<std::shared_ptr<const td::engine::eval::MetricCache>> m_pdm;
  td::engine::runtime::PlanRequest m_request;
};

}  // namespace td::studio
