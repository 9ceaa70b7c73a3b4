// `trajdiff train`: trains TrajDiff (or an ablation, or the Ego-MLP baseline) on a generated dataset.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/error.hpp"
#include "engine/model/config.hpp"
#include "engine/train/trainer.hpp"

namespace td::app {
namespace fs = std::filesystem;
namespace train = td::engine::train;

namespace {
std::atomic<bool> g_stop{false};

// First Ctrl-C: finish the step, save RUN/last.*, exit 0. A second one kills as usual.
extern "C" void onSigint(int) {
  g_stop.store(true);
  std::signal(SIGINT, SIG_DFL);
}

void applyAblation(const std::string& name, engine::model::ModelConfig& cfg, double constSigma) {
  if (name == "no-trajbev") cfg.useTrajBev = false;
  else if (name == "no-ego-bev") cfg.useEgoBev = false;
  else if (name == "no-bev-cross-attn") cfg.useBevCrossAttn = false;
  else if (name == "const-radius") cfg.target.constantSigma = constSigma;
  else
    throw engine::UsageError("--ablation '" + name +
                             "' is not one of no-trajbev, no-ego-bev, no-bev-cross-attn, const-radius");
}

std::string joinCommand(int argc, char** argv) {
  std::string s = "trajdiff";
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    const bool quote = a.find_first_of(" \t'\"$") != std::string::npos;
    s += " " + (quote ? "'" + a + "'" : a);
  }
  return s;
}

int64_t getInt64(const Args& a, const std::string& name, int64_t def) {
  if (!a.has(name)) return def;
  const std::string v = a.get(name);
  try {
    size_t used = 0;
    const long long r = std::stoll(v, &used);
    if (used != v.size()) throw std::invalid_argument(v);
    return r;
  } catch (const std::exception&) {
    throw engine::UsageError("--" + name + " expects an integer, got '" + v + "'");
  }
}
}  // namespace

int cmdTrain(int argc, char** argv) {
  Args args(argc, argv, 1, {"resume", "quiet"});
  if (args.help()) {
    std::cout
        << "usage: trajdiff train --config small|tiny|paper|FILE --data DIR --out RUN [options]\n"
           "  Trains with AdamW, linear warm-up then cosine decay, gradient clipping and the paper's loss\n"
           "  weights (200 focal + 10 diffusion; Ego-MLP: L1 on the poses). Writes RUN/train.jsonl,\n"
           "  RUN/config.json, RUN/command.txt, RUN/last.ckpt (+ last.state), RUN/best.ckpt (lowest\n"
           "  validation loss) and RUN/step_N.ckpt. Ctrl-C finishes the step, saves last and exits 0.\n"
           "options:\n"
           "  --epochs N (10)  --batch B (32)  --lr LR (6e-4)  --warmup STEPS (500)  --weight-decay W (1e-4)\n"
           "  --clip G (1.0, 0 = off)  --ckpt-every N (0 = off)  --max-steps N (0 = all epochs)\n"
           "  --log-every N (10)  --val-split val|none  --val-batches N (0 = whole split)  --seed S (0)\n"
           "  --device cpu|cuda  --workers N (2)  --threads N (LibTorch default)  --resume  --quiet\n"
           "  --variant trajdiff|ego_mlp  --ablation no-trajbev|no-ego-bev|no-bev-cross-attn|const-radius\n"
           "      (repeatable)  --const-sigma M (2.0, for const-radius)\n"
           "  --cache DIR|none (default DATA/.cache/<preset>)\n"
           "  data scaling (docs/model.md): --resample P  --resample-shift S (0.5)  --resample-lateral M (0.5)\n"
           "      --resample-heading RAD (0.05)  --noise-inject P  --noise-sigma M (0.5)\n"
           "  --resume continues RUN bit-exactly (same --seed and --batch; the run's model config is used).\n";
    return 0;
  }
  args.allowOnly({"config", "data", "out", "epochs", "batch", "lr", "warmup", "weight-decay", "clip", "ckpt-every",
                  "max-steps", "log-every", "val-split", "val-batches", "seed", "device", "workers", "threads",
                  "resume", "quiet", "variant", "ablation", "const-sigma", "cache", "resample", "resample-shift",
                  "resample-lateral", "resample-heading", "noise-inject", "noise-sigma", "help", "h"});
  train::TrainOptions o;
  o.dataDir = args.require("data");
  o.outDir = args.require("out");
  o.resume = args.has("resume");
  const bool haveRun = fs::exists(train::lastCheckpointPath(o.outDir));
  if (!(o.resume && haveRun)) {
    o.model = engine::model::loadModelConfig(args.require("config"));
    o.model.variant = args.get("variant", "trajdiff");
    const double constSigma = args.getDouble("const-sigma", 2.0);
    if (!(constSigma > 0)) throw engine::UsageError("--const-sigma must be > 0");
    for (const auto& a : args.getAll("ablation")) {
      if (o.model.variant == "ego_mlp") throw engine::UsageError("--ablation applies to --variant trajdiff only");
      applyAblation(a, o.model, constSigma);
      o.ablations.push_back(a);
    }
    if (!o.ablations.empty() || o.model.variant != "trajdiff") {
      std::string name = o.model.name;
      if (o.model.variant != "trajdiff") name += "+" + o.model.variant;
      for (const auto& a : o.ablations) name += "+" + a;
      o.model.name = name;
    }
  }
  o.epochs = args.getInt("epochs", o.epochs);
  o.batchSize = args.getInt("batch", o.batchSize);
  o.lr = args.getDouble("lr", o.lr);
  o.warmupSteps = getInt64(args, "warmup", o.warmupSteps);
  o.weightDecay = args.getDouble("weight-decay", o.weightDecay);
  o.clipNorm = args.getDouble("clip", o.clipNorm);
  o.ckptEvery = getInt64(args, "ckpt-every", 0);
  o.maxSteps = getInt64(args, "max-steps", 0);
  o.logEvery = getInt64(args, "log-every", o.logEvery);
  o.valSplit = args.get("val-split", "val");
  o.valBatches = args.getInt("val-batches", 0);
  o.seed = static_cast<uint64_t>(getInt64(args, "seed", 0));
  o.device = args.get("device", "cpu");
  o.workers = args.getInt("workers", o.workers);
  o.threads = args.getInt("threads", 0);
  o.cacheDir = args.get("cache", "");
  o.progress = !args.has("quiet");
  o.augment.resampleProb = args.getDouble("resample", 0.0);
  o.augment.maxTimeShift = args.getDouble("resample-shift", o.augment.maxTimeShift);
  o.augment.lateralJitter = args.getDouble("resample-lateral", o.augment.lateralJitter);
  o.augment.headingJitter = args.getDouble("resample-heading", o.augment.headingJitter);
  o.augment.noiseProb = args.getDouble("noise-inject", 0.0);
  o.augment.noiseSigma = args.getDouble("noise-sigma", o.augment.noiseSigma);
  o.commandLine = joinCommand(argc, argv);
  if (o.resume && haveRun && (args.has("config") || args.has("variant") || args.has("ablation")))
    std::cerr << "trajdiff train: --resume uses the model config saved in " << train::lastCheckpointPath(o.outDir)
              << "; --config/--variant/--ablation are ignored\n";

  g_stop.store(false);
  o.stop = &g_stop;
  train::Trainer trainer(o);
  auto previous = std::signal(SIGINT, onSigint);
  train::TrainSummary s;
  try {
    s = trainer.run();
  } catch (...) {
    std::signal(SIGINT, previous);
    throw;
  }
  std::signal(SIGINT, previous);
  std::cout << (s.interrupted ? "interrupted" : "finished") << " at step " << s.steps << " (" << s.stepsThisRun
            << " this run, " << s.epochsDone << " epochs), last loss " << s.lastLoss << ", "
            << s.samplesPerSecond << " samples/s\n"
            << "checkpoint: " << s.lastCheckpoint << "\n";
  if (std::isfinite(s.bestValLoss)) std::cout << "best validation loss: " << s.bestValLoss << "\n";
  return 0;
}

}  // namespace td::app
