// Trainer: the optimisation loop, logging, validation, checkpoints and resume (docs/model.md "Training").
#include "engine/train/trainer.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "engine/core/atomic_file.hpp"
#include "engine/core/durable_fs.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/progress.hpp"
#include "engine/data/dataset.hpp"
#include "engine/diffusion/normalization.hpp"
#include "engine/diffusion/scheduler.hpp"
#include "engine/model/batch_norm.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/train/data_loader.hpp"
#include "engine/train/losses.hpp"
#include "engine/train/pretrained_init.hpp"

namespace td::engine::train {
namespace fs = std::filesystem;

namespace {
constexpr const char* kStateFormat = "trajdiff-train-state-v2";  // a data-only tensor archive
constexpr const char* kLegacyStateFormat = "trajdiff-train-state-v1";  // LibTorch archive (before the link)
// A training step's phases as train.jsonl names them (mean ms per step over the log interval).
constexpr int kPhases = 6;
constexpr const char* kPhaseNames[kPhases] = {"ms_data", "ms_forward", "ms_backward", "ms_grad_shares",
                                              "ms_allreduce", "ms_optimizer"};
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

nlohmann::json optionsJson(const TrainOptions& o) {
  return {{"data", o.dataDir},
          {"out", o.outDir},
          {"train_split", o.trainSplit},
          {"val_split", o.valSplit},
          {"variant", o.model.variant},
          {"ablations", o.ablations},
          {"epochs", o.epochs},
          {"batch", o.batchSize},
          {"lr", o.lr},
          {"warmup", o.warmupSteps},
          {"weight_decay", o.weightDecay},
          {"clip", o.clipNorm},
          {"ckpt_every", o.ckptEvery},
          {"save_every", o.saveEvery},
          {"save_minutes", o.saveMinutes},
          {"max_steps", o.maxSteps},
          {"log_every", o.logEvery},
          {"val_batches", o.valBatches},
          {"val_pdms", o.valPdms},
          {"seed", o.seed},
          {"workers", o.workers},
          {"threads", o.threads},
          {"device", o.device},
          {"init", o.initFile},
          {"from", o.fromCheckpoint},
          {"freeze_backbone", o.freezeBackbone},
          {"bev_cache_bytes", o.bevCacheBytes},
          {"world", o.dist ? o.dist->world() : 1},
          {"augment",
           {{"resample_p", o.augment.resampleProb},
            {"resample_max_time_shift_s", o.augment.maxTimeShift},
            {"resample_lateral_m", o.augment.lateralJitter},
            {"resample_heading_rad", o.augment.headingJitter},
            {"noise_p", o.augment.noiseProb},
            {"noise_sigma_m", o.augment.noiseSigma}}}};
}

}  // namespace

double learningRate(int64_t step, double base, int64_t warmup, int64_t total) {
  if (step < warmup) return base * double(step + 1) / double(warmup);
  if (total <= warmup) return base;
  const double progress = std::min(1.0, double(step - warmup) / double(total - warmup));
  return base * 0.5 * (1.0 + std::cos(kPi * progress));
}

std::string lastCheckpointPath(const std::string& runDir) { return (fs::path(runDir) / "last.ckpt").string(); }
std::string lastStatePath(const std::string& runDir) { return (fs::path(runDir) / "last.state").string(); }
std::string lastLinkPath(const std::string& runDir) { return (fs::path(runDir) / "last").string(); }
bool runHasCheckpoint(const std::string& runDir) {
  std::error_code ec;
  return fs::exists(lastCheckpointPath(runDir), ec) || fs::is_symlink(lastLinkPath(runDir), ec);
}
std::string committedLastDir(const std::string& runDir) {
  std::error_code ec;
  const fs::path link = lastLinkPath(runDir);
  if (!fs::is_symlink(link, ec)) return "";
  const fs::path target = fs::read_symlink(link, ec);
  // Only a plain name made by saveLast: never follow a link out of the run folder.
  if (ec || target.has_parent_path() || target.string().rfind("last-", 0) != 0)
    throw InputError(link.string(), "is not a link to a last-STEP folder of this run");
  return (fs::path(runDir) / target).string();
}

struct Trainer::Impl {
  TrainOptions opt;
  torch::Device device{torch::kCPU};
  model::TrajDiff net{nullptr};
  model::EgoMlp mlp{nullptr};
  std::unique_ptr<diffusion::NoiseScheduler> sched;
  std::unique_ptr<diffusion::TrajectoryNormalizer> norm;
  std::unique_ptr<torch::optim::AdamW> optim;
  at::Generator lossGen;
  std::unique_ptr<FeatureStore> trainStore, valStore;
  std::unique_ptr<DataLoader> loader;
  GradientSync sync;
  StepCallback callback;
  ValidationScorer scorer;
  int rank = 0, world = 1;
  std::string datasetId;
  // Progress, all saved in the training state.
  int64_t step = 0, epoch = 0, batchInEpoch = 0;
  double bestVal = std::numeric_limits<double>::infinity();
  double bestPdms = -std::numeric_limits<double>::infinity();  // highest validation PDMS (best_pdms.ckpt)
  double elapsed = 0.0;  // seconds of training over all runs
  // The last committed save (RUN/last), so an unchanged position is not saved twice.
  struct Saved {
    bool valid = false;
    int64_t step = 0, epoch = 0, batchInEpoch = 0;
  } saved;
  Clock::time_point lastSave = Clock::now();
  unsigned saveCounter = 0;

  bool writer() const { return rank == 0; }
  int64_t rankBatch() const { return opt.batchSize / world; }
  torch::nn::Module& module() {
    return net ? static_cast<torch::nn::Module&>(*net) : static_cast<torch::nn::Module&>(*mlp);
  }
  std::string runFile(const std::string& name) const { return (fs::path(opt.outDir) / name).string(); }

  void validateOptions() const {
    if (opt.dataDir.empty()) throw UsageError("--data is required");
    if (opt.outDir.empty()) throw UsageError("--out is required");
    if (opt.epochs < 1) throw UsageError("--epochs must be >= 1");
    if (opt.batchSize < 1) throw UsageError("--batch must be >= 1");
    if (!(opt.lr > 0)) throw UsageError("--lr must be > 0");
    if (opt.warmupSteps < 0) throw UsageError("--warmup must be >= 0");
    if (!(opt.weightDecay >= 0)) throw UsageError("--weight-decay must be >= 0");
    if (!(opt.clipNorm >= 0)) throw UsageError("--clip must be >= 0 (0: off)");
    if (opt.ckptEvery < 0 || opt.maxSteps < 0) throw UsageError("--ckpt-every and --max-steps must be >= 0");
    if (opt.logEvery < 1) throw UsageError("--log-every must be >= 1");
    if (opt.saveEvery < 0) throw UsageError("--save-every must be >= 0 (0: not by steps)");
    if (!(opt.saveMinutes >= 0) || !std::isfinite(opt.saveMinutes))
      throw UsageError("--save-minutes must be a finite number >= 0 (0: not by time)");
    if (opt.workers < 0 || opt.workers > 64) throw UsageError("--workers must be in [0, 64]");
    if (opt.model.variant != "trajdiff" && opt.model.variant != "ego_mlp")
      throw UsageError("--variant must be trajdiff or ego_mlp");
    if (opt.valPdms < 0) throw UsageError("--val-pdms must be >= 0");
    if (opt.dist && opt.batchSize % opt.dist->world() != 0)
      throw UsageError("--batch " + std::to_string(opt.batchSize) + " (the global batch) must be a multiple of the " +
                       std::to_string(opt.dist->world()) + " ranks");
    opt.augment.validate();
  }

  // A new run's --init: ImageNet weights for the image encoder (before rank 0's weights are broadcast).
  nlohmann::json initReport;
  void applyInit() {
    if (opt.initFile.empty()) return;
    if (!net) throw UsageError("--init loads an image encoder: it applies to --variant trajdiff only");
    const InitReport r = loadImageEncoderInit(opt.initFile, *net->backbone->image_encoder);
    TD_INFO("--init " << opt.initFile << ": " << describe(r));
    initReport = {{"file", r.file},
                  {"matched", r.matched},
                  {"missing", r.missing},
                  {"unexpected", r.unexpected},
                  {"encoder_tensors", r.encoderTensors}};
  }

  // A new run's --from: every weight from a trained checkpoint (after --init, which it then overrides).
  void applyFrom() {
    if (opt.fromCheckpoint.empty()) return;
    const auto info = runtime::readCheckpointInfo(opt.fromCheckpoint);
    if (info.config.variant != opt.model.variant)
      throw InputError(opt.fromCheckpoint, "is a " + info.config.variant + " checkpoint; this run trains " +
                                               opt.model.variant);
    runtime::loadCheckpointWeights(opt.fromCheckpoint, module());
    TD_INFO("--from " << opt.fromCheckpoint << ": " << info.config.name << " at step " << info.meta.step
                      << " (" << info.meta.datasetId << ")");
    initReport["from"] = {{"file", opt.fromCheckpoint},
                          {"step", info.meta.step},
                          {"config", info.config.name},
                          {"dataset", info.meta.datasetId}};
  }

  void buildModel(bool fresh = false) {
    opt.model.validate();
    torch::manual_seed(opt.seed);  // the initial weights depend on the seed only
    if (opt.model.variant == "ego_mlp") {
      mlp = model::EgoMlp(opt.model);
      if (fresh) applyFrom();
      mlp->to(device);
    } else {
      net = model::TrajDiff(opt.model);
      if (fresh) applyInit(), applyFrom();
      net->to(device);
    }
    if (opt.freezeBackbone) {
      if (!net) throw UsageError("--freeze-backbone applies to --variant trajdiff only");
      for (auto& p : net->backbone->parameters()) p.set_requires_grad(false);
    }
    sched = std::make_unique<diffusion::NoiseScheduler>(opt.model.diffusion);
    norm = std::make_unique<diffusion::TrajectoryNormalizer>(opt.model.norm);
    optim = std::make_unique<torch::optim::AdamW>(trainable(),
                                                  torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weightDecay));
    lossGen = at::detail::createCPUGenerator(opt.seed ^ 0x7d1ff00dULL);
    if (world > 1) {
      // Same seed gives the same weights everywhere; broadcasting rank 0's makes it a guarantee.
      std::vector<torch::Tensor> state;
      for (const auto& p : module().parameters()) state.push_back(p);
      for (const auto& b : module().buffers()) state.push_back(b);
      opt.dist->broadcast(state);
    }
  }

  // --freeze-backbone: F_bev by scene token, computed once by the frozen backbone (eval mode, no
  // gradient) and kept up to opt.bevCacheBytes. The camera and LiDAR of a scene do not change between
  // epochs (augmentation moves the ego poses only), so a kept F_bev is the one the backbone would give
  // (up to the rounding of another batch composition).
  std::unordered_map<std::string, torch::Tensor> bevCache;
  int64_t bevCacheUsed = 0;
  torch::Tensor frozenBev(const TrainBatch& b) {
    torch::NoGradGuard ng;
    const int64_t n = b.inputs.camera.size(0);
    if (int64_t(b.tokens.size()) != n) return net->backbone(b.inputs.camera, b.inputs.lidar).bev;
    std::vector<int64_t> missing;
    for (int64_t i = 0; i < n; ++i)
      if (!bevCache.count(b.tokens[size_t(i)])) missing.push_back(i);
    std::vector<torch::Tensor> rows(static_cast<size_t>(n));
    if (!missing.empty()) {
      const auto idx = torch::tensor(missing, torch::kLong).to(b.inputs.camera.device());
      const torch::Tensor fresh =
          net->backbone(b.inputs.camera.index_select(0, idx), b.inputs.lidar.index_select(0, idx)).bev;
      for (size_t j = 0; j < missing.size(); ++j) {
        const torch::Tensor row = fresh[int64_t(j)];
        rows[size_t(missing[j])] = row;
        const int64_t bytes = row.numel() * int64_t(row.element_size());
        if (bevCacheUsed + bytes > opt.bevCacheBytes) continue;
        bevCache.emplace(b.tokens[size_t(missing[j])], row.clone());
        bevCacheUsed += bytes;
      }
    }
    for (int64_t i = 0; i < n; ++i)
      if (!rows[size_t(i)].defined()) rows[size_t(i)] = bevCache.at(b.tokens[size_t(i)]);
    return torch::stack(rows);
  }

  // The parameters the optimiser updates: all of them unless --freeze-backbone.
  std::vector<torch::Tensor> trainable() {
    std::vector<torch::Tensor> out;
    for (const auto& p : module().parameters())
      if (p.requires_grad()) out.push_back(p);
    return out;
  }

  std::string cacheFor(const data::TrainingSet& set) const {
    if (opt.cacheDir == "none") return "";
    if (!opt.cacheDir.empty()) return opt.cacheDir;
    const fs::path preferred = fs::path(opt.dataDir) / ".cache" / set.preset().name;
    std::error_code ec;
    fs::create_directories(preferred, ec);
    if (!ec && access(preferred)) return preferred.string();
    const fs::path fallback = fs::path(opt.outDir) / "cache" / set.preset().name;
    TD_WARN("cannot write the feature cache in " << preferred.string() << "; using " << fallback.string());
    return fallback.string();
  }
  static bool access(const fs::path& dir) {
    const auto probe = dir / ".write_probe";
    std::ofstream f(probe);
    if (!f) return false;
    f.close();
    std::error_code ec;
    fs::remove(probe, ec);
    return true;
  }

  void checkPreset(const data::TrainingSet& set, const std::string& split) const {
    const auto& p = set.preset();
    const auto& c = opt.model;
    if (p.cameraWidth != c.camWidth || p.cameraHeight != c.camHeight || p.lidarBins != c.lidarSize ||
        std::abs(p.lidarRange - c.lidarRange) > 1e-9)
      throw InputError(opt.dataDir, "split '" + split + "' has preset '" + p.name + "' (camera " +
                                        std::to_string(p.cameraWidth) + "x" + std::to_string(p.cameraHeight) +
                                        ", LiDAR " + std::to_string(p.lidarBins) + ") but config '" + c.name +
                                        "' expects camera " + std::to_string(c.camWidth) + "x" +
                                        std::to_string(c.camHeight) + ", LiDAR " + std::to_string(c.lidarSize));
  }

  void openData() {
    auto set = data::TrainingSet::open(opt.dataDir, opt.trainSplit);
    checkPreset(set, opt.trainSplit);
    if (set.size() == 0) throw InputError(opt.dataDir, "split '" + opt.trainSplit + "' has no usable scenes");
    const std::string cache = cacheFor(set);
    trainStore = std::make_unique<FeatureStore>(std::move(set), cache);
    if (!opt.valSplit.empty() && opt.valSplit != "none") {
      auto vs = data::TrainingSet::open(opt.dataDir, opt.valSplit);
      checkPreset(vs, opt.valSplit);
      if (vs.size() == 0)
        TD_WARN("validation split '" << opt.valSplit << "' has no scenes; no validation");
      else
        valStore = std::make_unique<FeatureStore>(std::move(vs), cache);
    }
    try {
      const auto info = data::readDatasetInfo(opt.dataDir);
      datasetId = fs::path(opt.dataDir).lexically_normal().filename().string() + " (preset " + info.preset +
                  ", seed " + std::to_string(info.seed) + ", " + std::to_string(info.logs.size()) + " logs)";
    } catch (const Error&) {
      datasetId = opt.dataDir;
    }
    LoaderOptions lo;
    lo.batchSize = int(rankBatch());
    lo.seed = opt.seed;
    lo.workers = opt.workers;
    lo.prefetch = opt.prefetch;
    lo.augment = opt.augment.resampleProb > 0 || opt.augment.noiseProb > 0;
    lo.augmentation = opt.augment;
    lo.rank = rank, lo.world = world;
    loader = std::make_unique<DataLoader>(*trainStore, opt.model, lo);
    if (loader->batchesPerEpoch() == 0)
      throw InputError(opt.dataDir, "split '" + opt.trainSplit + "' has " + std::to_string(trainStore->size()) +
                                        " scenes, fewer than one batch of " + std::to_string(opt.batchSize) +
                                        (world > 1 ? " (over " + std::to_string(world) + " ranks)" : ""));
  }

  // ---- checkpoints and state ----
  runtime::CheckpointMeta meta(const nlohmann::json& extra = nlohmann::json::object()) const {
    runtime::CheckpointMeta m;
    m.step = step;
    m.datasetId = datasetId;
    m.extra = extra;
    m.extra["epoch"] = epoch;
    m.extra["batch_in_epoch"] = batchInEpoch;
    m.extra["ablations"] = opt.ablations;
    m.extra["train"] = optionsJson(opt);
    return m;
  }
  void saveModel(const std::string& path, const nlohmann::json& extra = nlohmann::json::object()) {
    runtime::saveCheckpoint(path, module(), opt.model, meta(extra));
  }
  // The checkpoint and the training state go into a new folder RUN/last-STEP-PID-N, fsynced; then the
  // link RUN/last is renamed onto it (the commit), then the previous folder is removed. At every instant
  // RUN/last names one complete, resumable pair. Any failure (disk full, …) removes the new folder and
  // leaves the committed pair as it was.
  void saveLast() {
    if (!writer()) return;
    if (saved.valid && saved.step == step && saved.epoch == epoch && saved.batchInEpoch == batchInEpoch) return;
    const fs::path run(opt.outDir);
    const std::string name = "last-" + std::to_string(step) + "-" + std::to_string(::getpid()) + "-" +
                             std::to_string(saveCounter++);
    const fs::path dir = run / name;
    try {
      std::error_code ec;
      fs::create_directories(run);
      if (!fs::create_directory(dir, ec) || ec)
        throw InputError(dir.string(), "cannot create the checkpoint folder: " + (ec ? ec.message() : "exists"));
      writeState((dir / "train.state").string());
      saveModel((dir / "model.ckpt").string());
      fsyncDirectory(dir.string());
      replaceWithSymlink(lastLinkPath(opt.outDir), name);  // the commit
    } catch (const std::exception& e) {
      std::error_code ec;
      fs::remove_all(dir, ec);
      const std::string kept = saved.valid ? "the run stays resumable from step " + std::to_string(saved.step)
                                           : "nothing was committed yet";
      throw InputError(opt.outDir, "cannot save the run at step " + std::to_string(step) + " (" +
                                       firstLine(e.what()) + "); " + kept);
    }
    saved = {true, step, epoch, batchInEpoch};
    lastSave = Clock::now();
    removeStaleLastDirs(name);
    // The fixed names, through the link (replaces a pre-link run's regular files once the link exists).
    for (const auto& [file, inside] : {std::pair{lastCheckpointPath(opt.outDir), "last/model.ckpt"},
                                       std::pair{lastStatePath(opt.outDir), "last/train.state"}}) {
      std::error_code ec;
      if (!fs::is_symlink(file, ec) || fs::read_symlink(file, ec) != inside) replaceWithSymlink(file, inside);
    }
  }
  // Folders last-* other than the committed one: the previous pair, or a save cut short by a crash.
  void removeStaleLastDirs(const std::string& keep) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(opt.outDir, ec)) {
      const std::string n = e.path().filename().string();
      const bool stale = (n.rfind("last-", 0) == 0 && n != keep && !e.is_symlink()) || n.rfind("last.tmp.", 0) == 0 ||
                         n.rfind("last.ckpt.tmp.", 0) == 0 || n.rfind("last.state.tmp.", 0) == 0;
      if (stale) fs::remove_all(e.path(), ec);
    }
  }

  void writeState(const std::string& path) {
    nlohmann::json h = {{"step", step},
                        {"epoch", epoch},
                        {"batch_in_epoch", batchInEpoch},
                        {"best_val", std::isfinite(bestVal) ? nlohmann::json(bestVal) : nlohmann::json(nullptr)},
                        {"best_val_pdms", std::isfinite(bestPdms) ? nlohmann::json(bestPdms) : nlohmann::json(nullptr)},
                        {"elapsed", elapsed},
                        {"seed", opt.seed},
                        {"batch", opt.batchSize},
                        {"world", world}};  // resume needs the same world
    runtime::NamedTensors t;
    // AdamW: per parameter (by its index in the one parameter group) the step count and both moments.
    const auto& params = optim->param_groups().at(0).params();
    nlohmann::json adam = nlohmann::json::array();
    for (size_t i = 0; i < params.size(); ++i) {
      auto it = optim->state().find(c10::guts::to_string(params[i].unsafeGetTensorImpl()));
      if (it == optim->state().end()) continue;
      const auto& st = static_cast<const torch::optim::AdamWParamState&>(*it->second);
      const std::string k = "adamw." + std::to_string(i) + ".";
      adam.push_back({{"index", i}, {"step", st.step()}, {"amsgrad", st.max_exp_avg_sq().defined()}});
      t.emplace_back(k + "exp_avg", st.exp_avg());
      t.emplace_back(k + "exp_avg_sq", st.exp_avg_sq());
      if (st.max_exp_avg_sq().defined()) t.emplace_back(k + "max_exp_avg_sq", st.max_exp_avg_sq());
    }
    h["adamw"] = {{"params", params.size()}, {"state", adam}};
    t.emplace_back("loss_generator", lossGen.get_state());
    t.emplace_back("torch_generator", at::detail::getDefaultCPUGenerator().get_state());
    if (device.is_cuda()) t.emplace_back("cuda_generator", at::globalContext().defaultGenerator(device).get_state());
    try {
      runtime::writeTensorArchive(path, kStateFormat, h, t);
    } catch (const c10::Error& e) {
      throw InputError(path, "cannot write training state: " + firstLine(e.what_without_backtrace()));
    }
  }

  void loadLast() {
    const std::string dir = committedLastDir(opt.outDir);
    if (dir.empty()) {
      std::error_code ec;
      if (fs::is_regular_file(lastStatePath(opt.outDir), ec))
        throw InputError(lastStatePath(opt.outDir),
                         std::string("a training state from an older TrajDiff (") + kLegacyStateFormat +
                             ", a LibTorch archive): it is not read, as loading it would need TorchScript; the run "
                             "cannot be resumed, but its last.ckpt still loads for plan, eval and info");
      throw InputError(lastLinkPath(opt.outDir), "missing: the run has no committed checkpoint to resume");
    }
    const std::string ckpt = (fs::path(dir) / "model.ckpt").string(), state = (fs::path(dir) / "train.state").string();
    const auto info = runtime::readCheckpointInfo(ckpt);
    // The run's own model config wins (the normalisation, switches and sizes it was trained with).
    opt.model = info.config;
    buildModel();
    runtime::loadCheckpointWeights(ckpt, module());
    const auto a = runtime::readTensorArchive(state, kStateFormat, true);
    std::map<std::string, torch::Tensor> tensors(a.tensors.begin(), a.tensors.end());
    auto tensor = [&](const std::string& name) {
      auto it = tensors.find(name);
      if (it == tensors.end()) throw InputError(state, "training state has no tensor '" + name + "'");
      return it->second;
    };
    const auto& m = a.manifest;
    try {
      step = m.at("step").get<int64_t>();
      epoch = m.at("epoch").get<int64_t>();
      batchInEpoch = m.at("batch_in_epoch").get<int64_t>();
      bestVal = m.at("best_val").is_null() ? std::numeric_limits<double>::infinity() : m.at("best_val").get<double>();
      // States written before best_pdms.ckpt existed have no best_val_pdms: the next validation PDMS writes it.
      bestPdms = m.contains("best_val_pdms") && !m.at("best_val_pdms").is_null()
                     ? m.at("best_val_pdms").get<double>()
                     : -std::numeric_limits<double>::infinity();
      elapsed = m.at("elapsed").get<double>();
      if (info.meta.step != step)
        throw InputError(state, "training state is at step " + std::to_string(step) + " but " + ckpt +
                                    " is at step " + std::to_string(info.meta.step));
      const uint64_t seed = m.at("seed").get<uint64_t>();
      const int64_t batch = m.at("batch").get<int64_t>();
      if (seed != opt.seed || batch != opt.batchSize)
        throw UsageError("--resume needs the run's own --seed and --batch (" + state + " has seed " +
                         std::to_string(seed) + ", batch " + std::to_string(batch) + ")");
      if (const int64_t w = m.at("world").get<int64_t>(); w != world)
        throw UsageError("--resume needs the run's own number of ranks (" + state + " was trained on " +
                         std::to_string(w) + ", this launch has " + std::to_string(world) + ")");
      const auto& params = optim->param_groups().at(0).params();
      if (m.at("adamw").at("params").get<size_t>() != params.size())
        throw InputError(state, "training state is for " + std::to_string(m.at("adamw").at("params").get<size_t>()) +
                                    " parameters, the model has " + std::to_string(params.size()));
      for (const auto& e : m.at("adamw").at("state")) {
        const size_t i = e.at("index").get<size_t>();
        if (i >= params.size()) throw InputError(state, "AdamW state for parameter " + std::to_string(i) + " out of range");
        const std::string k = "adamw." + std::to_string(i) + ".";
        auto st = std::make_unique<torch::optim::AdamWParamState>();
        st->step(e.at("step").get<int64_t>());
        st->exp_avg(tensor(k + "exp_avg").to(device));
        st->exp_avg_sq(tensor(k + "exp_avg_sq").to(device));
        if (e.at("amsgrad").get<bool>()) st->max_exp_avg_sq(tensor(k + "max_exp_avg_sq").to(device));
        if (st->exp_avg().sizes() != params[i].sizes() || st->exp_avg_sq().sizes() != params[i].sizes())
          throw InputError(state, "AdamW moments of parameter " + std::to_string(i) + " do not match its shape");
        optim->state()[c10::guts::to_string(params[i].unsafeGetTensorImpl())] = std::move(st);
      }
    } catch (const nlohmann::json::exception& e) {
      throw InputError(state, std::string("training state manifest is malformed: ") + e.what());
    }
    try {
      lossGen.set_state(tensor("loss_generator"));
      {
        at::Generator def = at::detail::getDefaultCPUGenerator();  // a handle onto the global generator
        std::lock_guard<std::mutex> lock(def.mutex());
        def.set_state(tensor("torch_generator"));
      }
      if (device.is_cuda() && tensors.count("cuda_generator")) {
        at::Generator def = at::globalContext().defaultGenerator(device);
        std::lock_guard<std::mutex> lock(def.mutex());
        def.set_state(tensor("cuda_generator"));
      }
    } catch (const c10::Error& e) {
      throw InputError(state, "training state has an invalid generator state: " + firstLine(e.what_without_backtrace()));
    }
    saved = {true, step, epoch, batchInEpoch};
  }

  // ---- logs ----
  void appendLog(const nlohmann::json& j) {
    if (!writer()) return;
    std::ofstream f(runFile("train.jsonl"), std::ios::app);
    if (!f) throw InputError(runFile("train.jsonl"), "cannot append to the training log");
    f << j.dump() << "\n";
    f.flush();
    if (!f) throw InputError(runFile("train.jsonl"), "cannot append to the training log (disk full?)");
  }
  // On resume: drop log lines written after the saved step (they will be written again).
  void truncateLog() {
    if (!writer()) return;
    const std::string path = runFile("train.jsonl");
    if (!fs::exists(path)) return;
    std::istringstream in(readFile(path));
    std::string line, kept;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      try {
        auto j = nlohmann::json::parse(line);
        if (j.value("step", int64_t(0)) > step) continue;
      } catch (const std::exception&) {
        continue;  // a line torn by a crash
      }
      kept += line + "\n";
    }
    writeFileAtomic(path, kept);
  }
  void writeRunFiles() {
    if (!writer()) return;
    nlohmann::json cfg = {{"model", opt.model}, {"train", optionsJson(opt)}, {"dataset", datasetId}};
    writeFileAtomic(runFile("config.json"), cfg.dump(2) + "\n");
    if (!initReport.is_null()) writeFileAtomic(runFile("init.json"), initReport.dump(2) + "\n");
    std::string cmd;
    if (opt.resume && fs::exists(runFile("command.txt"))) cmd = readFile(runFile("command.txt"));
    cmd += (opt.commandLine.empty() ? std::string("(library call)") : opt.commandLine) + "\n";
    writeFileAtomic(runFile("command.txt"), cmd);
  }

  // ---- one step ----
  struct StepResult {
    double loss = 0, bev = 0, diffusion = 0, gradNorm = 0, lr = 0;
    // measureShares: the L2 norms of the gradients of ω1·L_bev and ω2·L_diff (Eq. 14's two terms), before
    // clipping, over all parameters and over the parameters both reach (the backbone, the status
    // encoder and the heatmap branch; the DiT gets L_diff only). Several ranks: the mean of the ranks'.
    bool shares = false;
    double gradBev = 0, gradDiff = 0, gradBevShared = 0, gradDiffShared = 0;
    // Where the step's time went, seconds: forward (inputs to the device, the loss), backward, the
    // gradient-share pass, the all-reduce (several ranks), clipping + the AdamW step.
    double tForward = 0, tBackward = 0, tShares = 0, tAllReduce = 0, tOptim = 0;
  };
  // The split costs one more backward pass through the focal term's graph, so it runs on logged steps
  // only; the update itself is the same either way (total.backward() as usual).
  StepResult trainStep(const TrainBatch& cpu, bool& stopAll, bool measureShares) {
    auto tic = Clock::now();
    auto lap = [&tic]() {
      const double dt = secondsSince(tic);
      tic = Clock::now();
      return dt;
    };
    if (world > 1) {
      // Dropout masks: a fresh, rank-distinct stream per step (so resume needs no per-rank state).
      at::Generator def = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(def.mutex());
      def.set_current_seed(opt.seed * 0x9E3779B97F4A7C15ULL + uint64_t(step) * 1000003ULL + uint64_t(rank) + 1);
    }
    TrainBatch b;
    b.inputs = cpu.inputs.to(device);
    b.trajectory = cpu.trajectory.to(device);
    b.heatmap = cpu.heatmap.to(device);
    b.tokens = cpu.tokens;
    module().train();
    if (opt.freezeBackbone) {
      net->backbone->eval();  // frozen: no dropout, fixed batch-norm statistics
      b.inputs.bev = frozenBev(b);
    }
    optim->zero_grad();
    StepResult r;
    torch::Tensor total;
    auto params = trainable();
    std::vector<torch::Tensor> gradBev;  // per parameter; undefined where the focal term does not reach
    if (net) {
      LossShard shard;
      shard.world = world;
      shard.globalBatch = opt.batchSize;
      shard.offset = int64_t(rank) * rankBatch();
      shard.sumOverRanks = [this](double v) { return opt.dist->sum(v); };
      auto L = trajDiffLoss(net, *sched, *norm, b, lossGen, world > 1 ? &shard : nullptr);
      total = L.total;
      r.bev = L.bev.item<double>();
      r.diffusion = L.diffusion.item<double>();
      r.tForward = lap();
      if (measureShares && L.bev.requires_grad())
        gradBev = torch::autograd::grad({L.bev * net->cfg.target.wBev}, params, {}, /*retain_graph=*/true,
                                        /*create_graph=*/false, /*allow_unused=*/true);
      r.tShares = lap();
    } else {
      total = torch::l1_loss(mlp(b.inputs.status), b.trajectory);  // Ego-MLP: L1 on the poses
      r.tForward = lap();
    }
    total.backward();
    r.loss = total.item<double>();
    r.tBackward = lap();
    if (!gradBev.empty()) {
      // This rank's gradients before the all-reduce: total = ω1·∇L_bev + ω2·∇L_diff.
      double bev2 = 0, diff2 = 0, bevShared2 = 0, diffShared2 = 0;
      for (size_t i = 0; i < params.size(); ++i) {
        const auto& g = params[i].grad();
        if (!g.defined()) continue;
        if (gradBev[i].defined()) {
          const double b2 = gradBev[i].pow(2).sum().item<double>(), d2 = (g - gradBev[i]).pow(2).sum().item<double>();
          bev2 += b2, bevShared2 += b2, diff2 += d2, diffShared2 += d2;
        } else {
          diff2 += g.pow(2).sum().item<double>();
        }
      }
      r.shares = true;
      r.gradBev = std::sqrt(bev2), r.gradDiff = std::sqrt(diff2);
      r.gradBevShared = std::sqrt(bevShared2), r.gradDiffShared = std::sqrt(diffShared2);
      r.tShares += lap();
    }
    lap();
    if (sync) sync(params);
    if (world > 1) {
      // One flat all-reduce: the gradients, the step's losses (logged as global means), the stop flag and
      // (on logged steps, on every rank alike) the gradient norms of the two loss terms.
      std::vector<double> scalars{r.loss, r.bev, r.diffusion, stopAll ? 1.0 : 0.0};
      if (r.shares) scalars.insert(scalars.end(), {r.gradBev, r.gradDiff, r.gradBevShared, r.gradDiffShared});
      opt.dist->averageGradients(params, scalars);
      r.loss = scalars[0], r.bev = scalars[1], r.diffusion = scalars[2];
      stopAll = scalars[3] > 0;
      if (r.shares) r.gradBev = scalars[4], r.gradDiff = scalars[5], r.gradBevShared = scalars[6], r.gradDiffShared = scalars[7];
    }
    r.tAllReduce = lap();
    r.gradNorm = torch::nn::utils::clip_grad_norm_(
        params, opt.clipNorm > 0 ? opt.clipNorm : std::numeric_limits<double>::infinity());
    r.lr = learningRate(step, opt.lr, opt.warmupSteps, totalSteps());
    for (auto& group : optim->param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(r.lr);
    optim->step();
    r.tOptim = lap();
    return r;
  }

  int64_t totalSteps() const { return int64_t(opt.epochs) * loader->batchesPerEpoch(); }

  struct ValResult {
    double loss = 0, bev = 0, diffusion = 0, bevPerPositive = 0;
    int64_t scenes = 0;
  };
  ValResult validate() {
    ValResult v;
    if (!valStore) return v;
    module().eval();
    torch::NoGradGuard ng;
    LoaderOptions lo;
    lo.batchSize = opt.batchSize;
    lo.seed = opt.seed;
    lo.workers = opt.workers;
    lo.prefetch = opt.prefetch;
    lo.shuffle = false, lo.dropLast = false;
    DataLoader vl(*valStore, opt.model, lo);
    vl.start(0);
    // The same (t, ε) draws every epoch, so validation losses compare across epochs.
    auto gen = at::detail::createCPUGenerator(opt.seed ^ 0x5a1u);
    TrainBatch cpu;
    int batches = 0;
    while ((opt.valBatches <= 0 || batches < opt.valBatches) && vl.next(cpu)) {
      TrainBatch b;
      b.inputs = cpu.inputs.to(device);
      b.trajectory = cpu.trajectory.to(device);
      b.heatmap = cpu.heatmap.to(device);
      const double n = double(b.trajectory.size(0));
      if (net) {
        auto L = trajDiffLoss(net, *sched, *norm, b, gen);
        v.loss += n * L.total.item<double>(), v.bev += n * L.bev.item<double>(),
            v.diffusion += n * L.diffusion.item<double>(), v.bevPerPositive += n * L.bevPerPositive.item<double>();
      } else {
        v.loss += n * torch::l1_loss(mlp(b.inputs.status), b.trajectory).item<double>();
      }
      v.scenes += int64_t(n);
      ++batches;
    }
    if (v.scenes > 0)
      v.loss /= double(v.scenes), v.bev /= double(v.scenes), v.diffusion /= double(v.scenes),
          v.bevPerPositive /= double(v.scenes);
    return v;
  }

  // Quick PDMS of the current weights on the first opt.valPdms validation scenes (rank 0).
  void validatePdms() {
    if (opt.valPdms <= 0 || !scorer || opt.valSplit.empty() || opt.valSplit == "none") return;
    const std::string tmp = runFile(".val_pdms.ckpt");
    saveModel(tmp);
    const auto t0 = Clock::now();
    nlohmann::json r;
    try {
      r = scorer(tmp, opt.valPdms);
    } catch (...) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
    std::error_code ec;
    fs::remove(tmp, ec);
    nlohmann::json j = {{"step", step}, {"epoch", double(epoch + 1)}, {"time", elapsed},
                        {"val_pdms_seconds", secondsSince(t0)}};
    for (auto it = r.begin(); it != r.end(); ++it) j["val_" + it.key()] = it.value();
    appendLog(j);
    // The validation loss is a poor proxy for plan quality late in training (docs/model.md), so the
    // highest validation PDMS keeps its own checkpoint beside best.ckpt.
    if (r.contains("pdms") && r.at("pdms").is_number() && r.at("pdms").get<double>() > bestPdms) {
      bestPdms = r.at("pdms").get<double>();
      saveModel(runFile("best_pdms.ckpt"), {{"val_pdms", bestPdms}, {"val_pdms_scenes", r.value("scenes", 0)}});
    }
    TD_INFO("epoch " << epoch + 1 << ": validation PDMS " << r.value("pdms", 0.0) << " on " << r.value("scenes", 0)
                     << " scenes");
  }

  TrainSummary run() {
    if (writer()) {
      fs::create_directories(opt.outDir);
      // A save cut short by a crash leaves an uncommitted last-* folder: garbage, never read.
      const std::string committed = committedLastDir(opt.outDir);
      removeStaleLastDirs(committed.empty() ? "" : fs::path(committed).filename().string());
    }
    lastSave = Clock::now();
    writeRunFiles();
    if (opt.resume) truncateLog();
    else if (writer()) writeFileAtomic(runFile("train.jsonl"), "");

    TrainSummary s;
    const int64_t bpe = loader->batchesPerEpoch();
    const int64_t total = totalSteps();
    const int64_t stopAt = opt.maxSteps > 0 ? std::min(opt.maxSteps, total) : total;
    const int64_t startStep = step;
    ProgressBar bar(stopAt, "train", opt.progress && writer());
    bar.update(step);
    double sumLoss = 0, sumBev = 0, sumDiff = 0, intervalTime = 0, runTime = 0;
    double phaseTime[kPhases] = {};
    int64_t intervalSteps = 0, intervalSamples = 0, runSamples = 0;
    bool interrupted = false;
    TD_INFO("training " << opt.model.name << " (" << opt.model.variant << ") on " << trainStore->size()
                        << " scenes: " << bpe << " batches/epoch, steps " << step << " -> " << stopAt
                        << (trainStore->cacheDir().empty() ? "" : ", cache " + trainStore->cacheDir()));
    while (step < stopAt && !interrupted) {
      loader->start(epoch, batchInEpoch);
      TrainBatch batch;
      for (;;) {
        if (step >= stopAt) break;
        const auto t0 = Clock::now();
        if (!loader->next(batch)) break;
        const double tData = secondsSince(t0);
        bool stopNow = opt.stop && opt.stop->load();
        const bool logStep = (step + 1) % opt.logEvery == 0 || step + 1 == stopAt;
        const StepResult r = trainStep(batch, stopNow, logStep);
        const double dt = secondsSince(t0);
        ++step, ++batchInEpoch;
        const int64_t n = batch.trajectory.size(0) * world;  // samples over all ranks
        intervalTime += dt, runTime += dt, elapsed += dt;
        intervalSamples += n, runSamples += n, ++intervalSteps;
        sumLoss += r.loss, sumBev += r.bev, sumDiff += r.diffusion;
        const double phases[kPhases] = {tData, r.tForward, r.tBackward, r.tShares, r.tAllReduce, r.tOptim};
        for (int i = 0; i < kPhases; ++i) phaseTime[i] += phases[i];
        s.lastLoss = r.loss;
        if (!std::isfinite(r.loss)) throw Error("training diverged: loss is " + std::to_string(r.loss) +
                                                " at step " + std::to_string(step) + " (lower --lr?)");
        if (step % opt.logEvery == 0 || step == stopAt) {
          const double k = double(intervalSteps);
          nlohmann::json j = {{"step", step},
                              {"epoch", double(epoch) + double(batchInEpoch) / double(bpe)},
                              {"loss", sumLoss / k},
                              {"loss_bev", sumBev / k},
                              {"loss_diffusion", sumDiff / k},
                              {"lr", r.lr},
                              {"samples_per_s", intervalTime > 0 ? double(intervalSamples) / intervalTime : 0.0},
                              {"grad_norm", r.gradNorm},
                              {"time", elapsed}};
          // Mean milliseconds per step of each phase over the interval (the rest of "time" is logging,
          // validation and checkpoints).
          for (int i = 0; i < kPhases; ++i) j[kPhaseNames[i]] = 1000.0 * phaseTime[i] / k, phaseTime[i] = 0;
          if (opt.freezeBackbone) j["bev_cache_scenes"] = bevCache.size();  // this rank's kept F_bev
          if (r.shares) {
            // This step's split of the gradient between Eq. 14's terms (norms before clipping).
            auto share = [](double a, double b) { return a + b > 0 ? a / (a + b) : 0.0; };
            j["grad_norm_bev"] = r.gradBev, j["grad_norm_diffusion"] = r.gradDiff;
            j["grad_share_bev"] = share(r.gradBev, r.gradDiff);
            j["grad_norm_bev_shared"] = r.gradBevShared, j["grad_norm_diffusion_shared"] = r.gradDiffShared;
            j["grad_share_bev_shared"] = share(r.gradBevShared, r.gradDiffShared);
          }
          appendLog(j);
          sumLoss = sumBev = sumDiff = intervalTime = 0;
          intervalSteps = intervalSamples = 0;
        }
        std::ostringstream suffix;
        suffix << "ep " << epoch + 1 << "/" << opt.epochs << " loss " << r.loss;
        bar.update(step, suffix.str());
        if (callback) callback(step, r.loss);
        if (opt.ckptEvery > 0 && step % opt.ckptEvery == 0 && writer())
          saveModel(runFile("step_" + std::to_string(step) + ".ckpt"));
        // RUN/last every --save-every steps and every --save-minutes: a kill loses at most that much.
        if (writer() && ((opt.saveEvery > 0 && step % opt.saveEvery == 0) ||
                         (opt.saveMinutes > 0 && secondsSince(lastSave) >= 60.0 * opt.saveMinutes)))
          saveLast();
        // Several ranks: the all-reduced flag, so all stop at the same step; one: the flag as it is now.
        if (world > 1 ? stopNow : opt.stop && opt.stop->load()) {
          interrupted = true;
          break;
        }
      }
      if (!interrupted && batchInEpoch >= bpe) {
        const ValResult v = writer() ? validate() : ValResult{};  // the other ranks wait at the next step
        if (v.scenes > 0) {
          nlohmann::json j = {{"step", step},         {"epoch", double(epoch + 1)}, {"val_loss", v.loss},
                              {"val_loss_bev", v.bev}, {"val_loss_diffusion", v.diffusion},
                              {"val_focal_per_positive", v.bevPerPositive},
                              {"val_scenes", v.scenes}, {"time", elapsed}};
          appendLog(j);
          if (v.loss < bestVal) {
            bestVal = v.loss;
            if (writer()) saveModel(runFile("best.ckpt"), {{"val_loss", v.loss}});
          }
        }
        if (writer()) validatePdms();
        ++epoch, batchInEpoch = 0;
        ++s.epochsDone;
      }
    }
    bar.finish(interrupted ? "interrupted" : "");
    saveLast();
    if (world > 1) opt.dist->barrier();  // no rank leaves (and closes its sockets) before rank 0 saved
    s.steps = step;
    s.stepsThisRun = step - startStep;
    s.interrupted = interrupted;
    s.bestValLoss = bestVal;
    s.bestValPdms = bestPdms;
    s.samplesPerSecond = runTime > 0 ? double(runSamples) / runTime : 0.0;
    s.lastCheckpoint = lastCheckpointPath(opt.outDir);
    return s;
  }
};

Trainer::Trainer(TrainOptions opt) : m(std::make_unique<Impl>()) {
  m->opt = std::move(opt);
  auto& o = m->opt;
  m->validateOptions();
  if (o.dist) m->rank = o.dist->rank(), m->world = o.dist->world();
  if (o.threads > 0) at::set_num_threads(o.threads);
  try {
    m->device = torch::Device(o.device);
  } catch (const c10::Error&) {
    throw UsageError("unknown --device '" + o.device + "' (cpu, cuda, cuda:N)");
  }
  if (m->device.is_cuda() && !torch::cuda::is_available())
    throw Error("--device " + o.device + " requested but this LibTorch has no CUDA or no GPU is visible");
  const bool haveRun = runHasCheckpoint(o.outDir);
  if (o.resume && haveRun) {
    m->loadLast();
  } else {
    if (haveRun) throw UsageError(o.outDir + " already holds a run (last.ckpt); pass --resume or use a new --out");
    if (o.resume) TD_WARN("--resume: no " << lastCheckpointPath(o.outDir) << " yet, starting a new run");
    o.resume = false;
    m->buildModel(/*fresh=*/true);
  }
  m->openData();
  // Installed last: a constructor that throws leaves no reducer behind pointing at its group.
  if (m->world > 1) {
    Distributed* d = o.dist;
    model::setBatchStatsReducer([d](const torch::Tensor& t) { return d->allReduceSum(t); });  // SyncBatchNorm
  }
}

Trainer::~Trainer() {
  if (m && m->world > 1) model::setBatchStatsReducer({});
}
void Trainer::setGradientSync(GradientSync sync) { m->sync = std::move(sync); }
void Trainer::setStepCallback(StepCallback cb) { m->callback = std::move(cb); }
void Trainer::setValidationScorer(ValidationScorer scorer) { m->scorer = std::move(scorer); }
TrainSummary Trainer::run() { return m->run(); }
torch::nn::Module& Trainer::module() { return m->module(); }

}  // namespace td::engine::train
