// `trajdiff plan`: runs the planner on one scene of a dataset and prints the K trajectories.
#include <iomanip>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/error.hpp"
#include "engine/data/features.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/plan_input.hpp"
#include "engine/runtime/planner.hpp"

namespace td::app {
using namespace td::engine;

int cmdPlan(int argc, char** argv) {
  Args args(argc, argv, 1, {"json", "trace"});
  if (args.help()) {
    std::cout
        << "usage: trajdiff plan --data DIR [--split test] [--token T | --index N]\n"
           "                    (--ckpt FILE | --random-init CONFIG [--init-seed S])\n"
           "                    [--k 10] [--steps 20] [--eta 0] [--seed 0] [--sampler ddim|ddpm]\n"
           "                    [--device cpu|cuda] [--precision fp32|bf16] [--noise-scale S] [--json] [--trace]\n"
           "  Plans one scene: K trajectories of 8 poses (x, y, heading) at 0.5 s in the ego frame\n"
           "  (x forward, y left, metres). The chosen plan is the medoid of the K samples.\n"
           "  --noise-scale S draws x_T from N(0, S^2 I) (default: the checkpoint's, 1 = the paper's sampler).\n"
           "  --random-init plans with an untrained model of a preset (for testing the pipeline).\n"
           "  --precision bf16 runs the backbone and the matrix products in bfloat16 (CPU; faster on a CPU\n"
           "  with AVX512_BF16, trajectories within centimetres of fp32; docs/model.md \"Precision\").\n"
           "  --json prints everything as one JSON object (with --trace: every denoising step).\n";
    return 0;
  }
  args.allowOnly({"data", "split", "token", "index", "ckpt", "random-init", "init-seed", "k", "steps",
                  "eta", "seed", "sampler", "device", "precision", "json", "trace", "noise-scale"});
  const std::string dataDir = args.require("data");
  if (!args.has("ckpt") && !args.has("random-init"))
    throw UsageError("give a checkpoint (--ckpt FILE) or --random-init CONFIG");
  const std::string device = args.get("device", "cpu");
  std::unique_ptr<runtime::Planner> planner =
      args.has("ckpt") ? runtime::Planner::load(args.get("ckpt"), device)
                       : runtime::Planner::fromConfig(model::loadModelConfig(args.get("random-init")),
                                                      args.getInt("init-seed", 0, 0, std::numeric_limits<int>::max()), device);
  const auto& cfg = planner->config();
  auto set = data::TrainingSet::open(dataDir, args.get("split", "test"), cfg.name == "custom" ? "" : cfg.name);
  if (set.size() == 0) throw Error(dataDir + ": split '" + args.get("split", "test") + "' has no usable scenes");
  size_t idx = static_cast<size_t>(args.getInt("index", 0, 0, std::numeric_limits<int>::max()));
  if (args.has("token")) {
    const std::string tok = args.get("token");
    idx = set.size();
    for (size_t i = 0; i < set.size(); ++i)
      if (set.token(i) == tok) idx = i;
    if (idx == set.size()) throw Error(dataDir + ": token '" + tok + "' is not in split '" + args.get("split", "test") + "'");
  }
  if (idx >= set.size()) throw Error("--index " + std::to_string(idx) + " out of range (split has " + std::to_string(set.size()) + " scenes)");
  auto feats = set.load(idx);
  runtime::PlanRequest req;
  req.k = args.getInt("k", 10);
  req.steps = args.getInt("steps", -1);
  req.eta = args.getDouble("eta", -1.0);
  req.seed = static_cast<uint64_t>(args.getInt("seed", 0, 0, std::numeric_limits<int>::max()));
  req.sampler = args.get("sampler", "ddim");
  req.precision = args.getChoice("precision", engine::runtime::precisionNames(), "fp32");
  req.noiseScale = args.getDouble("noise-scale", -1.0);
  if (args.has("noise-scale") && !(req.noiseScale > 0)) throw UsageError("--noise-scale must be > 0");
  auto r = planner->plan(runtime::planInputFrom(feats), req);

  auto traj = [&](int i) {
    nlohmann::json a = nlohmann::json::array();
    for (int p = 0; p < r.numPoses; ++p) {
      const float* q = r.trajectory(i) + 3 * p;
      a.push_back({q[0], q[1], q[2]});
    }
    return a;
  };
  if (args.has("json")) {
    nlohmann::json j;
    j["token"] = feats.token;
    j["k"] = r.k;
    j["chosen"] = r.chosen;
    j["encode_ms"] = r.encodeMs;
    j["denoise_ms"] = r.denoiseMs;
    j["precision"] = req.precision;
    j["trajectories"] = nlohmann::json::array();
    for (int i = 0; i < r.k; ++i) j["trajectories"].push_back(traj(i));
    nlohmann::json target = nlohmann::json::array();
    for (const auto& p : feats.target) target.push_back({p.x, p.y, p.heading});
    j["target"] = target;
    if (args.has("trace")) {
      j["trace"] = {{"timesteps", r.trace.timesteps}, {"xt", r.trace.xt}, {"x0", r.trace.x0},
                    {"layout", "xt: [steps+1][K][T][3], x0: [steps][K][T][3]"}};
    }
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << "scene " << feats.token << "  (" << r.k << " samples, " << r.trace.numSteps << " "
            << req.sampler << " steps, encode " << std::fixed << std::setprecision(1) << r.encodeMs
            << " ms, denoise " << r.denoiseMs << " ms)\n";
  std::cout << std::setprecision(2);
  for (int i = 0; i < r.k; ++i) {
    std::cout << (i == r.chosen ? "* " : "  ") << "sample " << std::setw(2) << i << ":";
    for (int p = 0; p < r.numPoses; ++p) {
      const float* q = r.trajectory(i) + 3 * p;
      std::cout << " (" << q[0] << ", " << q[1] << ", " << q[2] << ")";
    }
    std::cout << "\n";
  }
  std::cout << "  target   :";
  for (const auto& p : feats.target) std::cout << " (" << p.x << ", " << p.y << ", " << p.heading << ")";
  std::cout << "\n";
  return 0;
}

}  // namespace td::app
