// Trainer: schedule values, data loader determinism and cache, resume bit-exactness, logs, checkpoints
// that runtime::Planner loads, ablation switches, Ego-MLP, and the stop flag.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/data/features.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/planner.hpp"
#include "engine/train/data_loader.hpp"
#include "engine/train/trainer.hpp"
#include "tests/engine/train/tiny_dataset.hpp"

using namespace td::engine;
namespace fs = std::filesystem;

namespace {
std::string freshDir(const std::string& name) {
  const std::string d = std::string(TD_BINARY_DIR) + "/test_out/train/" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

train::TrainOptions tinyOptions(const std::string& out) {
  train::TrainOptions o;
  o.dataDir = td::test::tinyDataset();
  o.outDir = out;
  o.model = model::loadModelConfig("tiny");
  o.cacheDir = std::string(TD_BINARY_DIR) + "/test_data/train_tiny_cache";
  o.epochs = 3;
  o.batchSize = 4;
  o.warmupSteps = 2;
  o.logEvery = 1;
  o.workers = 2;
  o.threads = 1;  // tiny tensors: a second intra-op thread only adds OpenMP barriers
  o.seed = 11;
  o.progress = false;
  return o;
}

std::vector<std::string> lines(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(f, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

// A short run of the tiny model (no validation) whose last.ckpt later runs start --from.
std::string trainedSource(const std::string& name, int64_t steps) {
  auto src = tinyOptions(freshDir(name));
  src.maxSteps = steps;
  src.valSplit = "none";
  {
    train::Trainer t(src);
    t.run();
  }
  return src.outDir + "/last.ckpt";
}

void expectSameParameters(torch::nn::Module& a, torch::nn::Module& b) {
  auto pa = a.named_parameters(true), pb = b.named_parameters(true);
  ASSERT_EQ(pa.size(), pb.size());
  for (const auto& p : pa) {
    const auto& q = pb[p.key()];
    ASSERT_TRUE(torch::equal(p.value(), q)) << p.key() << " differs by "
                                            << (p.value() - q).abs().max().item<double>();
  }
}
}  // namespace

TEST(Schedule, WarmupThenCosineHandValues) {
  // base 6e-4, 10 warm-up steps, 110 in total.
  EXPECT_NEAR(train::learningRate(0, 6e-4, 10, 110), 6e-5, 1e-15);
  EXPECT_NEAR(train::learningRate(4, 6e-4, 10, 110), 3e-4, 1e-15);
  EXPECT_NEAR(train::learningRate(9, 6e-4, 10, 110), 6e-4, 1e-15);
  EXPECT_NEAR(train::learningRate(10, 6e-4, 10, 110), 6e-4, 1e-15);  // cos 0
  // (35 - 10) / 100 = 1/4: ½(1 + cos π/4) = 0.853553390593...
  EXPECT_NEAR(train::learningRate(35, 6e-4, 10, 110), 6e-4 * 0.8535533905932737, 1e-15);
  EXPECT_NEAR(train::learningRate(60, 6e-4, 10, 110), 3e-4, 1e-15);  // half way
  EXPECT_NEAR(train::learningRate(85, 6e-4, 10, 110), 6e-4 * 0.1464466094067262, 1e-15);
  EXPECT_NEAR(train::learningRate(110, 6e-4, 10, 110), 0.0, 1e-15);
  EXPECT_NEAR(train::learningRate(3, 1e-3, 0, 4), 1e-3 * 0.5 * (1 + std::cos(td::engine::kPi * 0.75)), 1e-15);
}

TEST(DataLoader, EpochOrderIsAPermutationFixedBySeedAndEpoch) {
  auto a = train::epochOrder(50, 3, 0, true), b = train::epochOrder(50, 3, 0, true);
  auto c = train::epochOrder(50, 3, 1, true), d = train::epochOrder(50, 4, 0, true);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_NE(a, d);
  std::sort(c.begin(), c.end());
  for (size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c[i], i);
  EXPECT_EQ(train::epochOrder(5, 3, 0, false), (std::vector<size_t>{0, 1, 2, 3, 4}));
}

TEST(DataLoader, CacheRoundTripsAndIsUsedOnTheSecondPass) {
  const std::string cache = freshDir("cache");
  auto set = data::TrainingSet::open(td::test::tinyDataset(), "train");
  ASSERT_GE(set.size(), 8u);
  const data::SceneFeatures f = set.load(0);
  train::FeatureStore store(data::TrainingSet::open(td::test::tinyDataset(), "train"), cache);
  const train::CachedSample first = store.get(0);
  EXPECT_EQ(store.decodes(), 1);
  const train::CachedSample second = store.get(0);
  EXPECT_EQ(store.hits(), 1);
  EXPECT_EQ(first.camera, f.camera.rgb);
  EXPECT_EQ(second.camera, f.camera.rgb);
  EXPECT_EQ(second.lidar, f.lidar.data);  // counts / 5: exact
  for (int i = 0; i < 8; ++i) EXPECT_EQ(second.ego.target[size_t(i)].x, f.target[size_t(i)].x);
  EXPECT_EQ(second.ego.status, f.status);
  // A truncated cache file is detected by its size and rebuilt.
  std::string path;
  for (const auto& e : fs::directory_iterator(cache)) path = e.path().string();
  const std::string bytes = readFile(path);
  writeFileAtomic(path, bytes.substr(0, bytes.size() - 7));
  EXPECT_THROW(train::FeatureStore::deserialize(readFile(path), path), InputError);
  const train::CachedSample third = store.get(0);
  EXPECT_EQ(store.decodes(), 2);
  EXPECT_EQ(third.camera, f.camera.rgb);
  EXPECT_EQ(readFile(path).size(), bytes.size());
}

TEST(DataLoader, SameBatchesForAnyWorkerCount) {
  auto cfg = model::loadModelConfig("tiny");
  train::FeatureStore store(data::TrainingSet::open(td::test::tinyDataset(), "train"),
                            std::string(TD_BINARY_DIR) + "/test_data/train_tiny_cache");
  std::vector<std::vector<train::TrainBatch>> runs;
  for (int workers : {0, 1, 3}) {
    train::LoaderOptions lo;
    lo.batchSize = 3;
    lo.seed = 5;
    lo.workers = workers;
    lo.prefetch = 2;
    lo.augment = true;
    lo.augmentation.resampleProb = 0.5;
    lo.augmentation.noiseProb = 0.3;
    train::DataLoader loader(store, cfg, lo);
    std::vector<train::TrainBatch> got;
    for (int64_t epoch = 0; epoch < 2; ++epoch) {
      loader.start(epoch);
      for (train::TrainBatch b; loader.next(b);) got.push_back(b);
    }
    EXPECT_EQ(int64_t(got.size()), 2 * loader.batchesPerEpoch());
    runs.push_back(std::move(got));
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].size(), runs[0].size());
    for (size_t i = 0; i < runs[0].size(); ++i) {
      EXPECT_TRUE(torch::equal(runs[r][i].inputs.camera, runs[0][i].inputs.camera));
      EXPECT_TRUE(torch::equal(runs[r][i].inputs.lidar, runs[0][i].inputs.lidar));
      EXPECT_TRUE(torch::equal(runs[r][i].inputs.status, runs[0][i].inputs.status));
      EXPECT_TRUE(torch::equal(runs[r][i].trajectory, runs[0][i].trajectory));
      EXPECT_TRUE(torch::equal(runs[r][i].heatmap, runs[0][i].heatmap));
    }
  }
  // The camera conversion equals the planner's (runtime/planner.cpp) bit for bit.
  {
    auto one = train::collate({store.get(0)}, cfg);
    const auto s0 = store.get(0);
    auto ref = torch::from_blob(const_cast<uint8_t*>(s0.camera.data()), {1, s0.camHeight, s0.camWidth, 3}, torch::kUInt8)
                   .permute({0, 3, 1, 2})
                   .to(torch::kFloat32)
                   .div(255.0);
    EXPECT_TRUE(torch::equal(one.inputs.camera, ref));
  }
  // Epochs differ in order; the heatmap peaks at 1 (Eq. 11) where a waypoint falls in the grid.
  EXPECT_FALSE(torch::equal(runs[0][0].trajectory, runs[0][runs[0].size() / 2].trajectory));
  EXPECT_NEAR(runs[0][0].heatmap.max().item<double>(), 1.0, 1e-6);
  // Shards: rank 1 of 2 gets the odd global batches of the rank-0-of-1 order.
  train::LoaderOptions lo;
  lo.batchSize = 3, lo.seed = 5, lo.workers = 0, lo.rank = 1, lo.world = 2;
  lo.augment = true, lo.augmentation.resampleProb = 0.5, lo.augmentation.noiseProb = 0.3;
  train::DataLoader sharded(store, cfg, lo);
  sharded.start(0);
  train::TrainBatch b;
  ASSERT_TRUE(sharded.next(b));
  EXPECT_TRUE(torch::equal(b.trajectory, runs[0][1].trajectory));
}

TEST(Trainer, ResumeIsBitExact) {
  const std::string a = freshDir("straight"), b = freshDir("resumed");
  auto oa = tinyOptions(a);
  oa.maxSteps = 6;
  oa.augment.resampleProb = 0.5;
  train::Trainer straight(oa);
  auto sa = straight.run();
  EXPECT_EQ(sa.steps, 6);

  auto ob = tinyOptions(b);
  ob.maxSteps = 3;
  ob.augment.resampleProb = 0.5;
  { train::Trainer first(ob); EXPECT_EQ(first.run().steps, 3); }
  ob.maxSteps = 6;
  ob.resume = true;
  train::Trainer second(ob);
  auto sb = second.run();
  EXPECT_EQ(sb.steps, 6);
  EXPECT_EQ(sb.stepsThisRun, 3);
  expectSameParameters(straight.module(), second.module());
  EXPECT_EQ(sa.lastLoss, sb.lastLoss);
  // The logs agree step by step in the loss terms (times differ).
  auto la = lines(a + "/train.jsonl"), lb = lines(b + "/train.jsonl");
  ASSERT_EQ(la.size(), lb.size());
  for (size_t i = 0; i < la.size(); ++i) {
    auto ja = nlohmann::json::parse(la[i]), jb = nlohmann::json::parse(lb[i]);
    EXPECT_EQ(ja["step"], jb["step"]);
    if (ja.contains("loss")) {
      EXPECT_EQ(ja["loss"].get<double>(), jb["loss"].get<double>()) << la[i];
    }
  }
  // A run folder is never overwritten by accident.
  EXPECT_THROW(train::Trainer again(tinyOptions(b)), UsageError);
}

TEST(Trainer, WritesLogsAndPlannerLoadableCheckpoints) {
  const std::string out = freshDir("logs");
  auto o = tinyOptions(out);
  o.epochs = 2;
  o.ckptEvery = 2;
  o.commandLine = "trajdiff train --config tiny";
  train::Trainer t(o);
  auto s = t.run();
  EXPECT_FALSE(s.interrupted);
  EXPECT_EQ(s.epochsDone, 2);
  const auto log = lines(out + "/train.jsonl");
  int trainLines = 0, valLines = 0;
  int64_t lastStep = 0;
  for (const auto& l : log) {
    auto j = nlohmann::json::parse(l);
    if (j.contains("val_loss")) {
      ++valLines;
      EXPECT_GT(j["val_scenes"].get<int>(), 0);
      EXPECT_TRUE(std::isfinite(j["val_loss"].get<double>()));
      continue;
    }
    ++trainLines;
    for (const char* k : {"step", "epoch", "loss", "loss_bev", "loss_diffusion", "lr", "samples_per_s", "grad_norm", "time"})
      EXPECT_TRUE(j.contains(k)) << k << " missing in " << l;
    EXPECT_EQ(j["step"].get<int64_t>(), lastStep + 1);
    lastStep = j["step"].get<int64_t>();
    EXPECT_GT(j["samples_per_s"].get<double>(), 0);
    EXPECT_GT(j["loss_bev"].get<double>(), 0);
    EXPECT_NEAR(j["loss"].get<double>(), 200 * j["loss_bev"].get<double>() + 10 * j["loss_diffusion"].get<double>(),
                1e-3 * j["loss"].get<double>());
  }
  EXPECT_EQ(trainLines, s.steps);
  EXPECT_EQ(valLines, 2);
  // The first step uses the warm-up lr: 6e-4 · 1/2.
  EXPECT_NEAR(nlohmann::json::parse(log[0])["lr"].get<double>(), 3e-4, 1e-12);
  EXPECT_TRUE(fs::exists(out + "/best.ckpt"));
  EXPECT_TRUE(fs::exists(out + "/step_2.ckpt"));
  EXPECT_EQ(readFile(out + "/command.txt"), "trajdiff train --config tiny\n");
  auto cfg = nlohmann::json::parse(readFile(out + "/config.json"));
  EXPECT_EQ(cfg["model"]["name"], "tiny");
  EXPECT_EQ(cfg["train"]["batch"], 4);

  auto info = runtime::readCheckpointInfo(out + "/last.ckpt");
  EXPECT_EQ(info.meta.step, s.steps);
  EXPECT_DOUBLE_EQ(info.config.norm.xHi, o.model.norm.xHi);  // the normalisation travels with it
  auto planner = runtime::Planner::load(out + "/last.ckpt");
  auto set = data::TrainingSet::open(o.dataDir, "val");
  auto f = set.load(0);
  runtime::PlanInput in;
  in.camWidth = f.camera.width, in.camHeight = f.camera.height, in.cameraRgb = f.camera.rgb;
  in.lidarSize = f.lidar.bins, in.lidarBev = f.lidar.data, in.status = f.status;
  runtime::PlanRequest req;
  req.k = 3;
  auto r = planner->plan(in, req);
  EXPECT_EQ(r.k, 3);
  for (float v : r.trajectories) EXPECT_TRUE(std::isfinite(v));
  // Weights equal the trained module's.
  model::TrajDiff reloaded(info.config);
  runtime::loadCheckpointWeights(out + "/last.ckpt", *reloaded);
  expectSameParameters(t.module(), *reloaded);
}

TEST(Trainer, AblationsAndEgoMlpBuildTheRightModel) {
  auto o = tinyOptions(freshDir("no_trajbev"));
  o.model.useTrajBev = false;
  o.maxSteps = 2;
  o.valSplit = "none";
  train::Trainer t(o);
  t.run();
  bool heatmapParams = false;
  for (const auto& p : t.module().named_parameters(true))
    if (p.key().rfind("trajbev.", 0) == 0) heatmapParams = true;
  EXPECT_FALSE(heatmapParams);
  for (const auto& l : lines(o.outDir + "/train.jsonl"))
    EXPECT_EQ(nlohmann::json::parse(l)["loss_bev"].get<double>(), 0.0);  // diffusion loss only
  EXPECT_FALSE(runtime::readCheckpointInfo(o.outDir + "/last.ckpt").config.useTrajBev);
  EXPECT_NO_THROW(runtime::Planner::load(o.outDir + "/last.ckpt"));

  auto e = tinyOptions(freshDir("ego_mlp"));
  e.model.variant = "ego_mlp";
  e.epochs = 8;
  e.lr = 3e-3;
  train::Trainer m(e);
  m.run();
  EXPECT_NE(dynamic_cast<model::EgoMlpImpl*>(&m.module()), nullptr);
  std::vector<double> val;
  for (const auto& l : lines(e.outDir + "/train.jsonl")) {
    auto j = nlohmann::json::parse(l);
    if (j.contains("val_loss")) val.push_back(j["val_loss"].get<double>());
  }
  ASSERT_EQ(val.size(), 8u);
  EXPECT_LT(val.back(), 0.97 * val.front());  // the validation L1 on the poses falls
  auto p = runtime::Planner::load(e.outDir + "/last.ckpt");
  EXPECT_EQ(p->config().variant, "ego_mlp");
}

// --from: a new run starts from a trained checkpoint's weights (fine-tuning) with a fresh schedule.
TEST(Trainer, FromCheckpointStartsANewRunFromItsWeights) {
  const std::string ckpt = trainedSource("from_source", 3);
  model::TrajDiff trained(runtime::readCheckpointInfo(ckpt).config);
  runtime::loadCheckpointWeights(ckpt, *trained);

  auto o = tinyOptions(freshDir("from_run"));
  o.fromCheckpoint = ckpt;
  o.maxSteps = 2;
  o.valSplit = "none";
  o.seed = 99;  // another seed would initialise other weights: the checkpoint's must win
  train::Trainer t(o);
  expectSameParameters(t.module(), *trained);  // before the first step
  auto s = t.run();
  EXPECT_EQ(s.steps, 2);  // its own step count, not the source's 3 + 2
  // Its own warm-up: the first step's lr is 6e-4 · 1/2 again.
  EXPECT_NEAR(nlohmann::json::parse(lines(o.outDir + "/train.jsonl")[0])["lr"].get<double>(), 3e-4, 1e-12);
  const auto init = nlohmann::json::parse(readFile(o.outDir + "/init.json"));
  EXPECT_EQ(init["from"]["file"], ckpt);
  EXPECT_EQ(init["from"]["step"], 3);
  EXPECT_EQ(runtime::readCheckpointInfo(o.outDir + "/last.ckpt").meta.extra["train"]["from"], ckpt);
  // The weights moved on from the source's.
  bool moved = false;
  auto pt = trained->named_parameters(true);
  for (const auto& p : t.module().named_parameters(true))
    if (!torch::equal(p.value(), pt[p.key()])) moved = true;
  EXPECT_TRUE(moved);

  // A checkpoint of another architecture or variant is refused naming the file.
  auto bad = tinyOptions(freshDir("from_bad"));
  bad.fromCheckpoint = ckpt;
  bad.model.useTrajBev = false;  // the checkpoint has trajbev.* tensors this model lacks
  try {
    train::Trainer x(bad);
    ADD_FAILURE() << "a mismatched --from loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(ckpt), std::string::npos) << e.what();
  }
  auto mlp = tinyOptions(freshDir("from_mlp"));
  mlp.fromCheckpoint = ckpt;
  mlp.model.variant = "ego_mlp";
  try {
    train::Trainer x(mlp);
    ADD_FAILURE() << "a trajdiff checkpoint loaded into the Ego-MLP";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("trajdiff checkpoint"), std::string::npos) << e.what();
  }
}

TEST(Trainer, FreezeBackboneKeepsItsWeightsAndBuffersAndTrainsTheRest) {
  const std::string ckpt = trainedSource("freeze_source", 2);
  model::TrajDiff trained(runtime::readCheckpointInfo(ckpt).config);
  runtime::loadCheckpointWeights(ckpt, *trained);

  auto o = tinyOptions(freshDir("freeze_run"));
  o.fromCheckpoint = ckpt;
  o.freezeBackbone = true;
  o.maxSteps = 3;
  o.valSplit = "none";
  train::Trainer t(o);
  t.run();
  auto& net = dynamic_cast<model::TrajDiffImpl&>(t.module());
  // The backbone: every weight and buffer (batch-norm running statistics: eval mode) as loaded.
  auto before = trained->backbone->named_parameters(true);
  for (const auto& p : net.backbone->named_parameters(true))
    EXPECT_TRUE(torch::equal(p.value(), before[p.key()])) << "backbone." << p.key() << " moved";
  auto beforeBuf = trained->backbone->named_buffers(true);
  for (const auto& b : net.backbone->named_buffers(true))
    EXPECT_TRUE(torch::equal(b.value(), beforeBuf[b.key()])) << "backbone buffer " << b.key() << " moved";
  // Everything else trains: the DiT and the TrajBEV encoder moved.
  bool ditMoved = false, trajbevMoved = false;
  auto all = trained->named_parameters(true);
  for (const auto& p : net.named_parameters(true)) {
    if (torch::equal(p.value(), all[p.key()])) continue;
    if (p.key().rfind("dit.", 0) == 0) ditMoved = true;
    if (p.key().rfind("trajbev.", 0) == 0) trajbevMoved = true;
    EXPECT_NE(p.key().rfind("backbone.", 0), 0u) << p.key();
  }
  EXPECT_TRUE(ditMoved);
  EXPECT_TRUE(trajbevMoved);
  EXPECT_TRUE(runtime::readCheckpointInfo(o.outDir + "/last.ckpt").meta.extra["train"]["freeze_backbone"]);

  // Resuming needs the flag again: the optimiser state holds the trained parameters only.
  auto r = o;
  r.resume = true;
  r.maxSteps = 4;
  r.freezeBackbone = false;
  EXPECT_THROW({ train::Trainer x(r); x.run(); }, Error);
  r.freezeBackbone = true;
  { train::Trainer x(r); EXPECT_EQ(x.run().steps, 4); }

  auto mlp = tinyOptions(freshDir("freeze_mlp"));
  mlp.model.variant = "ego_mlp";
  mlp.freezeBackbone = true;
  EXPECT_THROW(train::Trainer x(mlp), UsageError);
}

TEST(Trainer, FrozenBackboneFeaturesKeptInMemoryTrainAsRecomputedOnes) {
  const std::string source = trainedSource("bevcache_source", 2);
  auto run = [&](const std::string& name, int64_t cacheBytes) {
    auto o = tinyOptions(freshDir(name));
    o.fromCheckpoint = source;
    o.freezeBackbone = true;
    o.bevCacheBytes = cacheBytes;
    o.epochs = 3;  // every scene seen three times: epochs 2 and 3 read the kept F_bev
    o.valSplit = "none";
    train::Trainer t(o);
    t.run();
    std::vector<double> losses;
    size_t scenesKept = 0;
    for (const auto& l : lines(o.outDir + "/train.jsonl")) {
      const auto j = nlohmann::json::parse(l);
      if (j.contains("loss")) losses.push_back(j["loss"].get<double>());
      if (j.contains("bev_cache_scenes")) scenesKept = j["bev_cache_scenes"].get<size_t>();
    }
    EXPECT_EQ(scenesKept, cacheBytes > 0 ? 12u : 0u) << name;  // the tiny set's 12 training scenes
    return losses;
  };
  const auto kept = run("bevcache_kept", int64_t(1) << 30), recomputed = run("bevcache_none", 0);
  ASSERT_EQ(kept.size(), recomputed.size());
  ASSERT_GE(kept.size(), 6u);
  for (size_t i = 0; i < kept.size(); ++i)
    EXPECT_NEAR(kept[i], recomputed[i], 1e-4 * std::abs(recomputed[i])) << "logged step " << i;
}

TEST(Trainer, StopFlagSavesAResumableRun) {
  const std::string out = freshDir("stopped");
  std::atomic<bool> stop{false};
  auto o = tinyOptions(out);
  o.stop = &stop;
  train::Trainer t(o);
  t.setStepCallback([&](int64_t step, double) {
    if (step == 2) stop = true;
  });
  int synced = 0;
  t.setGradientSync([&](const std::vector<torch::Tensor>& params) {
    ++synced;
    EXPECT_FALSE(params.empty());
  });
  auto s = t.run();
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(s.steps, 2);
  EXPECT_EQ(synced, 2);
  EXPECT_EQ(runtime::readCheckpointInfo(out + "/last.ckpt").meta.step, 2);
  EXPECT_TRUE(fs::exists(out + "/last.state"));
}

TEST(Trainer, ClearErrorsForBadInput) {
  auto o = tinyOptions(freshDir("bad"));
  o.model = model::loadModelConfig("small");  // dataset is tiny
  EXPECT_THROW({ train::Trainer t(o); }, InputError);
  o = tinyOptions(freshDir("bad"));
  o.batchSize = 100000;
  EXPECT_THROW({ train::Trainer t(o); }, InputError);
  o = tinyOptions(freshDir("bad"));
  o.dataDir = "/nonexistent/dataset";
  EXPECT_THROW({ train::Trainer t(o); }, Error);
}

// RUN/last is committed every --save-every steps as one unit: a link to a folder holding both files.
TEST(Trainer, SavesLastPeriodicallyAsOneCommittedPair) {
  const std::string out = freshDir("periodic");
  auto o = tinyOptions(out);
  o.maxSteps = 5;
  o.saveEvery = 2;
  o.valSplit = "none";
  std::map<int64_t, std::string> committedAt;  // what RUN/last named when step N had just been taken
  train::Trainer t(o);
  t.setStepCallback([&](int64_t step, double) { committedAt[step] = train::committedLastDir(out); });
  t.run();
  auto stepOf = [](const std::string& dir) {
    const std::string n = fs::path(dir).filename().string();  // last-STEP-PID-N
    return dir.empty() ? int64_t(-1) : std::stoll(n.substr(5, n.find('-', 5) - 5));
  };
  EXPECT_EQ(stepOf(committedAt[1]), -1);  // nothing committed before the first save
  EXPECT_EQ(stepOf(committedAt[3]), 2);
  EXPECT_EQ(stepOf(committedAt[5]), 4);
  const std::string last = train::committedLastDir(out);
  EXPECT_EQ(stepOf(last), 5);
  EXPECT_TRUE(fs::is_symlink(out + "/last.ckpt"));
  EXPECT_TRUE(fs::is_symlink(out + "/last.state"));
  EXPECT_EQ(fs::canonical(out + "/last.ckpt"), fs::canonical(last + "/model.ckpt"));
  EXPECT_EQ(runtime::readCheckpointInfo(out + "/last.ckpt").meta.step, 5);
  int folders = 0;
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename().string().rfind("last-", 0) == 0) ++folders;
  EXPECT_EQ(folders, 1);  // the previous pairs were removed after each commit
  // A folder left by a save cut short is removed at the next start and never read.
  fs::create_directories(out + "/last-99-1-0");
  writeFileAtomic(out + "/last-99-1-0/model.ckpt", "half a file");
  auto r = tinyOptions(out);
  r.valSplit = "none";
  r.maxSteps = 6;
  r.resume = true;
  train::Trainer again(r);
  EXPECT_EQ(again.run().steps, 6);
  EXPECT_FALSE(fs::exists(out + "/last-99-1-0"));
}

TEST(Trainer, ARunFromBeforeTheLinkIsNotResumedThroughTorchScript) {
  const std::string out = freshDir("legacy_run");
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff net(cfg);
  runtime::saveCheckpoint(out + "/last.ckpt", *net, cfg, {});
  writeFileAtomic(out + "/last.state", "PK a LibTorch archive of the old trainer");
  auto o = tinyOptions(out);
  o.resume = true;
  try {
    train::Trainer t(o);
    FAIL() << "resumed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("older TrajDiff"), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), out + "/last.state");
  }
}
