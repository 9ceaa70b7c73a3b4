// The trainer behind `trajdiff train`: AdamW with linear warm-up + cosine decay, gradient clipping, the
// paper's loss weights (Eq. 14) or L1 for the Ego-MLP, JSONL logs, validation each epoch, checkpoints
// (last / best / every N steps) that runtime::Planner loads, and bit-exact resume.
#pragma once
#include <torch/torch.h>

#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/model/config.hpp"
#include "engine/train/augment.hpp"
#include "engine/train/distributed.hpp"

namespace td::engine::train {

// Learning rate at optimiser step `step` (0-based): linear warm-up base·(step+1)/warmup for
// step < warmup, then cosine base·½(1 + cos(π·(step − warmup)/(total − warmup))) down to 0 at `total`.
double learningRate(int64_t step, double base, int64_t warmup, int64_t total);

struct TrainOptions {
  std::string dataDir, outDir;
  std::string trainSplit = "train", valSplit = "val";  // valSplit "" or "none": no validation
  std::string cacheDir;       // "" : DATA/.cache/<preset>; "none": no disk cache
  model::ModelConfig model;   // variant and ablation switches already applied
  std::vector<std::string> ablations;  // recorded in the checkpoint metadata
  int epochs = 10;
  int batchSize = 32;
  double lr = 6e-4;           // paper §4.1
  int64_t warmupSteps = 500;
  double weightDecay = 1e-4;
  double clipNorm = 1.0;      // max global L2 norm of the gradients; 0: no clipping
  int64_t ckptEvery = 0;      // RUN/step_N.ckpt every N steps; 0: never
  int64_t saveEvery = 200;    // commit RUN/last (checkpoint + training state) every N steps; 0: not by steps
  double saveMinutes = 10.0;  // … and at least every M minutes of wall time; 0: not by time
  int64_t maxSteps = 0;       // stop after this many optimiser steps in total; 0: all epochs
  int64_t logEvery = 10;      // one JSONL line per this many steps
  int valBatches = 0;         // validation batches per epoch; 0: the whole split
  int valPdms = 0;            // scenes of the validation split scored with PDMS each epoch (needs a
                              // ValidationScorer; rank 0 only)
  uint64_t seed = 0;
  int workers = 2, prefetch = 4;
  int threads = 0;            // intra-op threads; 0: LibTorch's default
  std::string device = "cpu";
  // A torchvision / timm ResNet state_dict (torch.save) for the image encoder of a new run (`--init`):
  // its matched, missing and unexpected tensors go to RUN/init.json and the log. Not used on resume.
  std::string initFile;
  // A TrajDiff or Ego-MLP checkpoint whose weights a new run starts from (`--from`: fine-tuning), with a
  // fresh optimiser, step 0 and this run's own warm-up and cosine schedule. `model` must be the
  // checkpoint's config (`trajdiff train` reads it from the file); a mismatch is an error naming the
  // tensor. Recorded in RUN/init.json and the checkpoints' metadata; not used on resume.
  std::string fromCheckpoint;
  // TrajDiff only (`--freeze-backbone`): the scene backbone (image and LiDAR encoders, their fusion
  // and the BEV head: `TrajDiff::backbone`) keeps its weights and runs in eval mode (no dropout,
  // batch-norm running statistics); the optimiser holds the other parameters only. For a stage that
  // starts `--from` a trained checkpoint: the step skips the backbone's backward pass. A resumed run
  // must be given it again (the optimiser state is per trained parameter).
  bool freezeBackbone = false;
  // With freezeBackbone: each scene's F_bev is computed once by the frozen backbone and kept in memory
  // (per rank) up to this many bytes (`--bev-cache-mb`); scenes beyond it are recomputed at every step.
  // 0 keeps nothing. F_bev is 256 KiB a scene for `small`, 4 MiB for `paper`.
  int64_t bevCacheBytes = int64_t(4096) << 20;
  bool resume = false;
  bool progress = true;       // progress bar on stderr
  AugmentConfig augment;
  std::string commandLine;    // written to RUN/command.txt
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT): finish the step, save, return
  // Data-parallel training (not owned; null: one process). batchSize is then the global batch, split
  // evenly over the ranks; rank 0 writes logs and checkpoints; every rank reads its own shard.
  Distributed* dist = nullptr;
};

// Gradient hook, called after backward with the parameters, before the data-parallel all-reduce
// (TrainOptions::dist) and clipping: for custom gradient transforms and tests. Data parallelism itself
// does not use it.
using GradientSync = std::function<void(const std::vector<torch::Tensor>& params)>;
// Called after every optimiser step (tests, GUIs): step number (1-based) and the step's losses.
using StepCallback = std::function<void(int64_t step, double loss)>;
// Scores a checkpoint on the first `scenes` scenes of the validation split; returns the summary as
// {"pdms": .., "nc": .., "dac": .., "ttc": .., "ep": .., "comfort": .., "scenes": n}. Installed by the
// app (PDMS needs the evaluation set, which the engine's trainer never opens itself).
using ValidationScorer = std::function<nlohmann::json(const std::string& checkpoint, int scenes)>;

struct TrainSummary {
  int64_t steps = 0;         // optimiser steps done in total (including before a resume)
  int64_t stepsThisRun = 0;
  int epochsDone = 0;
  bool interrupted = false;  // stopped by the stop flag
  double lastLoss = 0.0, bestValLoss = 0.0;
  double bestValPdms = 0.0;  // -inf when no validation PDMS was scored (no --val-pdms)
  double samplesPerSecond = 0.0;  // this run, training steps only (no validation, no checkpointing)
  std::string lastCheckpoint;
};

class Trainer {
 public:
  explicit Trainer(TrainOptions opt);
  ~Trainer();
  void setGradientSync(GradientSync sync);
  void setStepCallback(StepCallback cb);
  void setValidationScorer(ValidationScorer scorer);
  TrainSummary run();
  // The model being trained (TrajDiff or EgoMlp).
  torch::nn::Module& module();

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

// Paths inside a run folder. RUN/last is a symbolic link to the committed folder RUN/last-STEP-… that holds
// model.ckpt and train.state, written and fsynced before the link is renamed onto it (one rename commits
// both); RUN/last.ckpt and RUN/last.state are fixed links through RUN/last.
std::string lastCheckpointPath(const std::string& runDir);   // RUN/last.ckpt (Planner-loadable)
std::string lastStatePath(const std::string& runDir);        // RUN/last.state (optimiser, RNG, data order)
std::string lastLinkPath(const std::string& runDir);         // RUN/last
// True when RUN holds a run to resume (RUN/last, or a pre-link run's RUN/last.ckpt).
bool runHasCheckpoint(const std::string& runDir);
// The committed folder RUN/last points at ("" when there is none, e.g. a run from before the link).
std::string committedLastDir(const std::string& runDir);

}  // namespace td::engine::train
