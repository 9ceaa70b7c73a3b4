// `trajdiff train`: trains TrajDiff (or an ablation, or the Ego-MLP baseline) on a generated dataset.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/lib_eval.hpp"
#include "app/lib_launch.hpp"
#include "engine/core/cpu_topology.hpp"
#include "engine/core/dir_lock.hpp"
#include "engine/core/error.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/planner.hpp"
#include "engine/train/distributed.hpp"
#include "engine/train/trainer.hpp"

namespace td::app {
namespace fs = std::filesystem;
namespace train = td::engine::train;

namespace {
std::atomic<bool> g_stop{false};

// First Ctrl-C or SIGTERM (what `timeout`, schedulers and `kill` send): finish the step, save RUN/last,
// exit 0. A second one kills as usual.
extern "C" void onStopSignal(int sig) {
  g_stop.store(true);
  std::signal(sig, SIG_DFL);
}

void applyAblation(const std::string& name, engine::model::ModelConfig& cfg, double constSigma) {
  if (name == "no-trajbev") cfg.useTrajBev = false;
  else if (name == "no-ego-bev") cfg.useEgoBev = false;
  else if (name == "no-bev-cross-attn") cfg.useBevCrossAttn = false;
  else if (name == "const-radius") cfg.target.constantSigma = constSigma;
  else if (name == "no-ego-status-condition") cfg.egoStatusCondition = false;
  else
    throw engine::UsageError("--ablation '" + name +
                             "' is not one of no-trajbev, no-ego-bev, no-bev-cross-attn, const-radius, "
                             "no-ego-status-condition");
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

// The trainer's per-epoch validation PDMS on the first `scenes` scenes of the validation split, by the
// evaluation protocol (one sample per scene, seeded from its token); with K > 1 also the medoid and
// best-of-K of the same samples.
train::ValidationScorer validationScorer(const std::string& dataDir, const std::string& split, int k,
                                         const std::string& device) {
  return [=](const std::string& ckpt, int scenes) {
    auto planner = engine::runtime::Planner::load(ckpt, device);
    engine::runtime::PlanRequest req;
    req.k = k;
    EvalJob job;
    job.dataDir = dataDir, job.split = split, job.plannerName = "ckpt";
    job.planner = planner.get();
    job.request = &req;
    job.limit = size_t(scenes);
    job.progress = false;
    const EvalOutcome out = runEval(job);
    const EvalSummary s = summarize(out.rows);
    const auto& m = s.overall.means;
    nlohmann::json j{{"pdms", m[6]}, {"nc", m[0]}, {"dac", m[1]}, {"ttc", m[3]},
                     {"ep", m[4]},   {"comfort", m[5]}, {"scenes", s.overall.scenes}};
    for (const char* other : {"medoid", "oracle"})
      if (out.bySelection.count(other))
        j[std::string("pdms_") + other] = summarize(out.bySelection.at(other)).overall.means[kScoreColumn];
    return j;
  };
}

int cmdTrain(int argc, char** argv) {
  Args args(argc, argv, 1, {"resume", "quiet", "freeze-backbone"});
  if (args.help()) {
    std::cout
        << "usage: trajdiff train --config small|tiny|paper|FILE --data DIR --out RUN [options]\n"
           "       trajdiff train --from CKPT --data DIR --out RUN [options]   (fine-tuning)\n"
           "  Trains with AdamW, linear warm-up then cosine decay, gradient clipping and the paper's loss\n"
           "  weights (200 focal + 10 diffusion; Ego-MLP: L1 on the poses). Writes RUN/train.jsonl,\n"
           "  RUN/config.json, RUN/command.txt, RUN/last.ckpt (+ last.state), RUN/best.ckpt (lowest\n"
           "  validation loss), RUN/best_pdms.ckpt (highest validation PDMS, with --val-pdms) and\n"
           "  RUN/step_N.ckpt. Ctrl-C or SIGTERM finishes the step, saves last and exits 0.\n"
           "  last (checkpoint + training state) is committed as one unit (RUN/last -> RUN/last-STEP-…/), so a\n"
           "  kill or a full disk at any moment leaves one complete pair that --resume continues from.\n"
           "options:\n"
           "  --epochs N (10)  --batch B (32)  --lr LR (6e-4)  --warmup STEPS (500)  --weight-decay W (1e-4)\n"
           "  --clip G (1.0, 0 = off)  --ckpt-every N (0 = off)  --max-steps N (0 = all epochs)\n"
           "  --save-every N (200)  commit RUN/last every N steps (0 = not by steps)\n"
           "  --save-minutes M (10)  … and at least every M minutes (0 = not by time)\n"
           "  --log-every N (10)  --val-split val|none  --val-batches N (0 = whole split)  --seed S (0)\n"
           "  --device cpu|cuda  --workers N (2)  --threads N (one per core)  --resume  --quiet\n"
           "  --val-pdms N (0)  each epoch, PDMS on the first N validation scenes, one sample per scene\n"
           "      --val-k K (1) samples per plan for it (K > 1: also the medoid's and the best-of-K PDMS)\n"
           "distributed data parallel (c10d Gloo; docs/training.md):\n"
           "  --nproc N   start N ranks on this machine (--batch stays the global batch, split evenly;\n"
           "              each rank gets --threads max(1, cores/N) unless --threads is given)\n"
           "  torchrun-style: with RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT set in the environment this\n"
           "              process is that rank (one per machine or per core; same command on every one)\n"
           "  --variant trajdiff|ego_mlp  --ablation no-trajbev|no-ego-bev|no-bev-cross-attn|const-radius|\n"
           "      no-ego-status-condition (repeatable)  --const-sigma M (2.0, for const-radius)\n"
           "loss (Eqs. 12-14; default: the config's target section, docs/model.md \"Losses\"):\n"
           "  --focal-reduction sum|mean|positives  --w-bev W1  --w-diff W2\n"
           "  --init FILE  a torchvision/timm ResNet state_dict (torch.save) for the image encoder of a new\n"
           "      run; matched, missing and unexpected tensors are reported and written to RUN/init.json\n"
           "  --from CKPT  a new run starting from a trained checkpoint's weights (fine-tuning): the model\n"
           "      (config, variant, ablations) is the checkpoint's, so --config is not needed; the optimiser,\n"
           "      step count and schedule start afresh; the loss flags above still apply\n"
           "  --freeze-backbone  keep the scene backbone's weights (camera/LiDAR encoders, fusion, BEV head;\n"
           "      eval mode) and train the rest: for a stage --from a trained checkpoint (give it again with\n"
           "      --resume); each scene's F_bev is computed once and kept in memory, up to --bev-cache-mb M\n"
           "      (4096) per rank\n"
           "  --train-split NAME (train)  the split or scene filter trained on, e.g. train.curated\n"
           "      (`trajdiff curate --data DIR --split train`: NAVSIM's navtrain is such a filter)\n"
           "  --cache DIR|none (default DATA/.cache/<preset>)\n"
           "  data scaling (docs/model.md): --resample P  --resample-shift S (0.5)  --resample-lateral M (0.5)\n"
           "      --resample-heading RAD (0.05)  --noise-inject P  --noise-sigma M (0.5)\n"
           "  --resume continues RUN bit-exactly (same --seed and --batch; the run's model config is used).\n";
    return 0;
  }
  args.allowOnly({"config", "data", "out", "epochs", "batch", "lr", "warmup", "weight-decay", "clip", "ckpt-every",
                  "max-steps", "save-every", "save-minutes", "log-every", "val-split", "val-batches", "seed", "device", "workers", "threads",
                  "resume", "quiet", "variant", "ablation", "const-sigma", "cache", "resample", "resample-shift",
                  "resample-lateral", "resample-heading", "noise-inject", "noise-sigma", "val-pdms", "val-k", "nproc",
                  "focal-reduction", "w-bev", "w-diff", "init", "from", "train-split", "freeze-backbone", "bev-cache-mb", "help",
                  "h"});
  const int nproc = args.getInt("nproc", 1);
  if (nproc < 1 || nproc > 256) throw engine::UsageError("--nproc must be in [1, 256]");
  engine::train::DistributedOptions dopt;
  const bool isRank = train::distributedOptionsFromEnvironment(dopt);
  if (nproc > 1) {
    if (isRank) throw engine::UsageError("--nproc cannot be used inside a launched rank (WORLD_SIZE is set)");
    if (!train::distributedAvailable())
      throw engine::Error("--nproc: this build has no c10d Gloo (install libgloo-dev and rebuild)");
    std::vector<std::string> child;
    for (int i = 0; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--nproc") {
        ++i;
        continue;
      }
      if (a.rfind("--nproc=", 0) == 0) continue;
      child.push_back(a);
    }
    if (!args.has("threads")) {
      const int cores = td::engine::physicalCoresAvailable();
      child.push_back("--threads");
      child.push_back(std::to_string(std::max(1, cores / nproc)));
    }
    return launchLocalRanks(nproc, child);
  }
  train::TrainOptions o;
  o.dataDir = args.require("data");
  o.outDir = args.require("out");
  // One writer per run folder: a second `train` into it fails here naming the first (rank 0 holds it
  // for a distributed run; the other ranks write nothing there).
  engine::DirLock outLock;
  if (!isRank || dopt.rank == 0) outLock = engine::DirLock(o.outDir);
  o.resume = args.has("resume");
  const bool haveRun = train::runHasCheckpoint(o.outDir);
  if (!(o.resume && haveRun) && args.has("from")) {
    // Fine-tuning: the checkpoint's model (config, variant, ablations) with its weights; only the loss
    // weights and the training options are this run's.
    for (const char* f : {"config", "variant", "ablation", "const-sigma", "init"})
      if (args.has(f))
        throw engine::UsageError(std::string("--from takes the model from the checkpoint; --") + f +
                                 " cannot change it (drop --" + f + ")");
    o.fromCheckpoint = args.get("from");
    const auto info = engine::runtime::readCheckpointInfo(o.fromCheckpoint);
    o.model = info.config;
    if (info.meta.extra.contains("ablations") && info.meta.extra["ablations"].is_array())
      for (const auto& a : info.meta.extra["ablations"])
        if (a.is_string()) o.ablations.push_back(a.get<std::string>());
  } else if (!(o.resume && haveRun)) {
    o.model = engine::model::loadModelConfig(args.require("config"));
    o.model.variant = args.get("variant", "trajdiff");
    const double constSigma = args.getDouble("const-sigma", 2.0);
    if (!(constSigma > 0)) throw engine::UsageError("--const-sigma must be > 0");
    for (const auto& a : args.getAll("ablation")) {
      if (o.model.variant == "ego_mlp") throw engine::UsageError("--ablation applies to --variant trajdiff only");
      applyAblation(a, o.model, constSigma);
      o.ablations.push_back(a);
    }
  }
  if (!(o.resume && haveRun)) {
    auto& t = o.model.target;
    t.focalReduction = args.getChoice("focal-reduction", {"sum", "mean", "positives"}, t.focalReduction);
    t.wBev = args.getDouble("w-bev", t.wBev);
    t.wDiff = args.getDouble("w-diff", t.wDiff);
    if (!(t.wBev >= 0) || !(t.wDiff > 0)) throw engine::UsageError("--w-bev must be >= 0 and --w-diff > 0");
    o.initFile = args.get("init", "");
    if (o.fromCheckpoint.empty() && (!o.ablations.empty() || o.model.variant != "trajdiff")) {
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
  o.saveEvery = getInt64(args, "save-every", o.saveEvery);
  o.saveMinutes = args.getDouble("save-minutes", o.saveMinutes);
  o.logEvery = getInt64(args, "log-every", o.logEvery);
  o.trainSplit = args.get("train-split", "train");
  o.freezeBackbone = args.has("freeze-backbone");
  const int64_t cacheMb = getInt64(args, "bev-cache-mb", 4096);
  if (cacheMb < 0) throw engine::UsageError("--bev-cache-mb must be >= 0");
  o.bevCacheBytes = cacheMb << 20;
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
  o.valPdms = args.getInt("val-pdms", 0);
  const int valK = args.getInt("val-k", 1);
  if (valK < 1) throw engine::UsageError("--val-k must be >= 1");
  o.commandLine = joinCommand(argc, argv);
  if (o.resume && haveRun &&
      (args.has("config") || args.has("variant") || args.has("ablation") || args.has("focal-reduction") ||
       args.has("w-bev") || args.has("w-diff") || args.has("init") || args.has("from")))
    std::cerr << "trajdiff train: --resume uses the model config and weights saved in "
              << train::lastCheckpointPath(o.outDir)
              << "; --config/--variant/--ablation/--focal-reduction/--w-bev/--w-diff/--init/--from are ignored\n";

  g_stop.store(false);
  o.stop = &g_stop;
  std::unique_ptr<train::Distributed> dist;
  if (isRank && dopt.world > 1) {
    dist = std::make_unique<train::Distributed>(dopt);
    o.dist = dist.get();
    if (dist->rank() != 0) o.progress = false;
  }
  train::Trainer trainer(o);
  if (o.valPdms > 0) trainer.setValidationScorer(validationScorer(o.dataDir, o.valSplit, valK, o.device));
  auto previous = std::signal(SIGINT, onStopSignal);
  auto previousTerm = std::signal(SIGTERM, onStopSignal);
  train::TrainSummary s;
  try {
    s = trainer.run();
  } catch (...) {
    std::signal(SIGINT, previous);
    std::signal(SIGTERM, previousTerm);
    throw;
  }
  std::signal(SIGINT, previous);
  std::signal(SIGTERM, previousTerm);
  if (dist && dist->rank() != 0) return 0;  // rank 0 reports for the launch
  std::cout << (s.interrupted ? "interrupted" : "finished") << " at step " << s.steps << " (" << s.stepsThisRun
            << " this run, " << s.epochsDone << " epochs), last loss " << s.lastLoss << ", "
            << s.samplesPerSecond << " samples/s\n"
            << "checkpoint: " << s.lastCheckpoint << "\n";
  if (std::isfinite(s.bestValLoss)) std::cout << "best validation loss: " << s.bestValLoss << "\n";
  if (std::isfinite(s.bestValPdms)) std::cout << "best validation PDMS: " << s.bestValPdms << "\n";
  return 0;
}

}  // namespace td::app
