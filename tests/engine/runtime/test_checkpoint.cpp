// Checkpoints: the data-only v2 format round-trips with identical outputs and is readable from Python
// without our code; mismatched configs name the parameter and both shapes; truncated, corrupt, altered,
// non-finite and code-carrying files are refused with the file named (and nothing in them runs); legacy
// v1 LibTorch archives still load through the restricted unpickler.
#include <gtest/gtest.h>
#include <torch/script.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/planner.hpp"
#include "engine/runtime/zip_archive.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {
std::string tmpPath(const std::string& name) {
  auto d = fs::path(TD_BINARY_DIR) / "test_out" / "checkpoint";
  fs::create_directories(d);
  return (d / name).string();
}
model::SceneBatch batch(const model::ModelConfig& c) {
  torch::manual_seed(123);
  return {torch::rand({1, 3, c.camHeight, c.camWidth}), torch::rand({1, 1, c.lidarSize, c.lidarSize}),
          torch::randn({1, 8}), torch::Tensor()};
}
// What saveCheckpoint wrote before the data-only format (trajdiff-checkpoint-v1): a LibTorch archive.
void saveLegacyCheckpoint(const std::string& path, const torch::nn::Module& module, const model::ModelConfig& cfg,
                          int64_t step) {
  torch::serialize::OutputArchive ar;
  ar.write("format", c10::IValue(std::string(runtime::kLegacyCheckpointFormat)));
  ar.write("config_json", c10::IValue(nlohmann::json(cfg).dump()));
  ar.write("meta_json", c10::IValue(nlohmann::json{{"version", "0.1.0"}, {"step", step}, {"dataset_id", "legacy"},
                                                   {"extra", nlohmann::json::object()}}
                                        .dump()));
  torch::serialize::OutputArchive weights;
  for (const auto& p : module.named_parameters(true)) weights.write(p.key(), p.value().detach());
  for (const auto& b : module.named_buffers(true)) weights.write(b.key(), b.value().detach(), true);
  ar.write("weights", weights);
  ar.save_to(path);
}
// Rewrites a ZIP with `edit` applied to one entry's bytes (fresh CRCs: an attacker's re-zip).
void rezip(const std::string& in, const std::string& out, const std::string& entry,
           const std::function<void(std::string&)>& edit) {
  const std::string bytes = readFile(in);
  runtime::ZipReader r(bytes, in);
  fs::remove(out);
  runtime::ZipWriter w(out);
  for (const auto& e : r.entries()) {
    std::string b = r.read(e);
    if (e.name == entry) edit(b);
    w.add(e.name, b);
  }
  w.finish();
}
std::string expectInputError(const std::function<void()>& f, const std::string& file) {
  try {
    f();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "accepted";
  return "";
}
bool sameParameters(torch::nn::Module& a, torch::nn::Module& b) {
  auto pa = a.named_parameters(true), pb = b.named_parameters(true);
  if (pa.size() != pb.size()) return false;
  for (const auto& p : pa)
    if (!torch::equal(p.value(), pb[p.key()])) return false;
  auto ba = a.named_buffers(true), bb = b.named_buffers(true);
  for (const auto& p : ba)
    if (!torch::equal(p.value(), bb[p.key()])) return false;
  return true;
}
int runCommand(const std::string& cmd, std::string* out = nullptr) {
  FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!f) return -1;
  std::string s;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, f)) s.append(buf, n);
  const int rc = ::pclose(f);
  if (out) *out = s;
  return rc;
}
const std::string kScripts = std::string(TD_SOURCE_DIR) + "/tests/engine/runtime/scripts/";
}  // namespace

TEST(Checkpoint, RoundTripIdenticalOutputs) {
  auto cfg = model::loadModelConfig("tiny");
  torch::manual_seed(1);
  model::TrajDiff a(cfg);
  // Non-trivial DiT output weights so the round trip is checked on a non-zero prediction.
  {
    torch::NoGradGuard ng;
    for (auto& p : a->dit->parameters()) p.add_(torch::randn_like(p) * 0.05);
  }
  a->eval();
  runtime::CheckpointMeta meta;
  meta.step = 1234;
  meta.datasetId = "unit-test";
  const auto path = tmpPath("a.ckpt");
  runtime::saveCheckpoint(path, *a, cfg, meta);
  auto info = runtime::readCheckpointInfo(path);
  EXPECT_EQ(info.format, runtime::kCheckpointFormat);
  EXPECT_EQ(info.meta.step, 1234);
  EXPECT_EQ(info.meta.datasetId, "unit-test");
  EXPECT_EQ(info.config.name, "tiny");
  torch::manual_seed(2);
  model::TrajDiff b(info.config);
  runtime::loadCheckpointWeights(path, *b);
  b->eval();
  auto in = batch(cfg);
  auto ea = a->encode(in), eb = b->encode(in);
  EXPECT_TRUE(torch::equal(ea.heatmap_logits, eb.heatmap_logits));
  auto xt = torch::randn({1, 8, 3});
  auto t = torch::full({1}, 321, torch::kLong);
  auto pa = a->denoise(xt, t, ea.cond), pb = b->denoise(xt, t, eb.cond);
  EXPECT_GT(pa.abs().max().item<float>(), 0.0f);
  EXPECT_TRUE(torch::equal(pa, pb));
  // BatchNorm running statistics (and the int64 num_batches_tracked) are buffers and travel too.
  EXPECT_TRUE(sameParameters(*a, *b));
  // The archive is a plain ZIP: manifest + one entry per tensor, no pickle, no code.
  const std::string bytes = readFile(path);
  runtime::ZipReader zip(bytes, path);
  ASSERT_NE(zip.find("manifest.json"), nullptr);
  for (const auto& e : zip.entries()) EXPECT_TRUE(e.name == "manifest.json" || e.name.rfind("tensors/", 0) == 0) << e.name;
  EXPECT_EQ(zip.entries().size(), a->named_parameters(true).size() + a->named_buffers(true).size() + 1);
}

TEST(Checkpoint, ReadableFromPythonWithoutOurCode) {
#ifndef TD_PYTHON
  GTEST_SKIP() << "no Python with numpy";
#else
  auto cfg = model::loadModelConfig("tiny");
  torch::manual_seed(4);
  model::TrajDiff a(cfg);
  runtime::CheckpointMeta meta;
  meta.step = 77;
  const auto path = tmpPath("py.ckpt");
  runtime::saveCheckpoint(path, *a, cfg, meta);
  std::string out;
  ASSERT_EQ(runCommand(std::string(TD_PYTHON) + " " + kScripts + "read_checkpoint.py " + path, &out), 0) << out;
  std::istringstream in(out);
  std::string fmt, name;
  size_t count = 0;
  int64_t step = 0;
  in >> fmt >> count >> name >> step;
  EXPECT_EQ(fmt, runtime::kCheckpointFormat);
  EXPECT_EQ(name, "tiny");
  EXPECT_EQ(step, 77);
  std::map<std::string, double> sums;
  std::string key, value;
  while (in >> key >> value) sums[key] = std::stod(value);
  ASSERT_EQ(sums.size(), count);
  size_t checked = 0;
  for (const auto& p : a->named_parameters(true)) {
    ASSERT_TRUE(sums.count(p.key())) << p.key();
    EXPECT_NEAR(sums[p.key()], p.value().to(torch::kDouble).sum().item<double>(), 1e-9) << p.key();
    ++checked;
  }
  EXPECT_GT(checked, 50u);
#endif
}

TEST(Checkpoint, MismatchedConfigNamesParameterAndShapes) {
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff a(cfg);
  const auto path = tmpPath("b.ckpt");
  runtime::saveCheckpoint(path, *a, cfg, {});
  auto other = cfg;
  other.dModel = 64;
  model::TrajDiff b(other);
  try {
    runtime::loadCheckpointWeights(path, *b);
    FAIL() << "mismatch accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("b.ckpt"), std::string::npos) << m;
    EXPECT_NE(m.find("parameter '"), std::string::npos) << m;
    EXPECT_NE(m.find("[32"), std::string::npos) << m;  // checkpoint shape
    EXPECT_NE(m.find("[64"), std::string::npos) << m;  // model shape
  }
  auto noTb = cfg;
  noTb.useTrajBev = false;
  model::TrajDiff c(noTb);
  try {
    runtime::loadCheckpointWeights(path, *c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unexpected parameter 'trajbev."), std::string::npos) << e.what();
  }
}

TEST(Checkpoint, TruncatedOrForeignFilesFailCleanly) {
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff a(cfg);
  const auto good = tmpPath("c.ckpt");
  runtime::saveCheckpoint(good, *a, cfg, {});
  auto bytes = readFile(good);
  const auto cut = tmpPath("truncated.ckpt");
  // Cut anywhere (inside a tensor, inside the manifest, inside the central directory): a clean error.
  for (size_t keep : {size_t(0), size_t(10), bytes.size() / 7, bytes.size() / 2, bytes.size() - 100, bytes.size() - 1}) {
    writeFileAtomic(cut, bytes.substr(0, keep));
    expectInputError([&] { runtime::readCheckpointInfo(cut); }, cut);
    model::TrajDiff b(cfg);
    expectInputError([&] { runtime::loadCheckpointWeights(cut, *b); }, cut);
  }
  const auto junk = tmpPath("junk.ckpt");
  writeFileAtomic(junk, "this is not a checkpoint at all");
  expectInputError([&] { runtime::readCheckpointInfo(junk); }, junk);
  // A LibTorch archive that is not ours.
  const auto foreign = tmpPath("foreign.pt");
  fs::remove(foreign);
  torch::serialize::OutputArchive ar;
  ar.write("x", torch::ones({2}));
  ar.save_to(foreign);
  EXPECT_NE(expectInputError([&] { runtime::readCheckpointInfo(foreign); }, foreign).find("format tag"), std::string::npos);
  const auto missing = tmpPath("missing.ckpt");
  EXPECT_NE(expectInputError([&] { runtime::readCheckpointInfo(missing); }, missing).find("no such"), std::string::npos);
  EXPECT_EQ(readFile(good), bytes);
}

TEST(Checkpoint, FlippedBytesAreCaughtByCrcAndSha256) {
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff a(cfg);
  const auto good = tmpPath("d.ckpt");
  runtime::saveCheckpoint(good, *a, cfg, {});
  const std::string tensor = "dit.blocks.0.cross_attn.in_proj_weight";
  std::string bytes = readFile(good);
  const runtime::ZipEntry* e = nullptr;
  runtime::ZipReader zip(bytes, good);
  e = zip.find("tensors/" + tensor);
  ASSERT_NE(e, nullptr);
  // A flipped byte in place: the ZIP CRC-32 catches it.
  std::string flipped = bytes;
  flipped[size_t(e->dataOffset + e->size / 2)] ^= 0x10;
  const auto bad = tmpPath("flipped.ckpt");
  writeFileAtomic(bad, flipped);
  model::TrajDiff b(cfg);
  auto m = expectInputError([&] { runtime::loadCheckpointWeights(bad, *b); }, bad);
  EXPECT_NE(m.find("CRC-32"), std::string::npos) << m;
  EXPECT_NE(m.find(tensor), std::string::npos) << m;
  // The same change re-zipped with fresh CRCs: the manifest's SHA-256 catches it and names the tensor.
  const auto altered = tmpPath("altered.ckpt");
  rezip(good, altered, "tensors/" + tensor, [](std::string& s) { s[s.size() / 2] ^= 0x10; });
  m = expectInputError([&] { runtime::loadCheckpointWeights(altered, *b); }, altered);
  EXPECT_NE(m.find("SHA-256"), std::string::npos) << m;
  EXPECT_NE(m.find("'" + tensor + "'"), std::string::npos) << m;
}

TEST(Checkpoint, NonFiniteWeightsAreRefusedNamingTheTensor) {
  auto cfg = model::loadModelConfig("tiny");
  for (float v : {std::nanf(""), INFINITY, -INFINITY}) {
    model::TrajDiff a(cfg);
    {
      torch::NoGradGuard ng;
      a->dit->named_parameters(false)["traj_pos"].view(-1)[3] = v;
    }
    const auto path = tmpPath("nan.ckpt");
    runtime::saveCheckpoint(path, *a, cfg, {});
    EXPECT_NO_THROW(runtime::readCheckpointInfo(path));  // the config is fine
    model::TrajDiff b(cfg);
    auto m = expectInputError([&] { runtime::loadCheckpointWeights(path, *b); }, path);
    EXPECT_NE(m.find("'dit.traj_pos'"), std::string::npos) << m;
    EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
    // Legacy files get the same check.
    const auto legacy = tmpPath("nan_v1.ckpt");
    fs::remove(legacy);
    saveLegacyCheckpoint(legacy, *a, cfg, 1);
    m = expectInputError([&] { runtime::loadCheckpointWeights(legacy, *b); }, legacy);
    EXPECT_NE(m.find("'dit.traj_pos'"), std::string::npos) << m;
  }
}

TEST(Checkpoint, ConfigInsideTheCheckpointIsValidatedNamingTheField) {
  auto cfg = model::loadModelConfig("tiny");
  struct Case {
    const char* field;
    std::function<void(nlohmann::json&)> edit;
  };
  const std::vector<Case> cases = {
      {"heads", [](nlohmann::json& j) { j["heads"] = 0; }},
      {"backbone.gpt_heads", [](nlohmann::json& j) { j["backbone"]["gpt_heads"] = 0; }},
      {"heatmap_downsample", [](nlohmann::json& j) { j["heatmap_downsample"] = 0; }},
      {"diffusion.beta_end", [](nlohmann::json& j) { j["diffusion"]["beta_end"] = 5.0; }},
      {"d_model", [](nlohmann::json& j) { j["d_model"] = 1000000000; }},
  };
  for (const auto& c : cases) {
    nlohmann::json j = cfg;
    c.edit(j);
    const auto path = tmpPath(std::string("cfg_") + c.field + ".ckpt");
    fs::remove(path);
    runtime::writeTensorArchive(path, runtime::kCheckpointFormat, {{"config", j}, {"meta", {{"step", 1}}}}, {});
    auto m = expectInputError([&] { runtime::readCheckpointInfo(path); }, path);
    EXPECT_NE(m.find("'" + std::string(c.field) + "'"), std::string::npos) << m;
    EXPECT_THROW(runtime::Planner::load(path), InputError);
    // And inside a legacy archive: config_json is validated the same way before any arithmetic.
    const auto legacy = tmpPath(std::string("cfg_v1_") + c.field + ".ckpt");
    fs::remove(legacy);
    torch::serialize::OutputArchive ar;
    ar.write("format", c10::IValue(std::string(runtime::kLegacyCheckpointFormat)));
    ar.write("config_json", c10::IValue(j.dump()));
    ar.write("meta_json", c10::IValue(std::string("{}")));
    torch::serialize::OutputArchive weights;
    ar.write("weights", weights);
    ar.save_to(legacy);
    m = expectInputError([&] { runtime::readCheckpointInfo(legacy); }, legacy);
    EXPECT_NE(m.find("'" + std::string(c.field) + "'"), std::string::npos) << m;
  }
}

TEST(Checkpoint, LegacyLibTorchArchivesStillLoadWithoutTorchScript) {
  auto cfg = model::loadModelConfig("tiny");
  torch::manual_seed(9);
  model::TrajDiff a(cfg);
  const auto legacy = tmpPath("legacy.ckpt");
  fs::remove(legacy);
  saveLegacyCheckpoint(legacy, *a, cfg, 42);
  auto info = runtime::readCheckpointInfo(legacy);
  EXPECT_EQ(info.format, runtime::kLegacyCheckpointFormat);
  EXPECT_EQ(info.meta.step, 42);
  EXPECT_EQ(info.meta.datasetId, "legacy");
  model::TrajDiff b(info.config);
  runtime::loadCheckpointWeights(legacy, *b);
  EXPECT_TRUE(sameParameters(*a, *b));
  // A flipped byte in a legacy tensor record: its ZIP CRC-32 refuses it.
  std::string bytes = readFile(legacy);
  runtime::ZipReader zip(bytes, legacy);
  const runtime::ZipEntry* rec = nullptr;
  for (const auto& e : zip.entries())
    if (e.name.find("/data/") != std::string::npos && e.size > 64) rec = &e;
  ASSERT_NE(rec, nullptr);
  bytes[size_t(rec->dataOffset + 5)] ^= 1;
  const auto bad = tmpPath("legacy_flipped.ckpt");
  writeFileAtomic(bad, bytes);
  EXPECT_NE(expectInputError([&] { runtime::loadCheckpointWeights(bad, *b); }, bad).find("CRC-32"), std::string::npos);
}

// The demo checkpoint (format v2) and the same weights as a v1 archive plan identical numbers.
TEST(Checkpoint, DemoPlansTheSameThroughTheLegacyAndTheNewFile) {
  const std::string demo = std::string(TD_SOURCE_DIR) + "/assets/demo/trajdiff_small.ckpt";
  auto info = runtime::readCheckpointInfo(demo);
  EXPECT_EQ(info.format, runtime::kCheckpointFormat);
  EXPECT_EQ(info.meta.step, 6336);  // stage 2 of scripts/train-demo.sh (a --from run, 33 epochs)
  model::TrajDiff net(info.config);
  runtime::loadCheckpointWeights(demo, *net);
  const auto legacy = tmpPath("demo_v1.ckpt");
  fs::remove(legacy);
  saveLegacyCheckpoint(legacy, *net, info.config, info.meta.step);
  auto pNew = runtime::Planner::load(demo), pOld = runtime::Planner::load(legacy);
  runtime::PlanInput in;
  const auto& c = info.config;
  torch::manual_seed(5);
  auto cam = (torch::rand({c.camHeight, c.camWidth, 3}) * 255).to(torch::kUInt8);
  in.camWidth = c.camWidth, in.camHeight = c.camHeight;
  in.cameraRgb.assign(cam.data_ptr<uint8_t>(), cam.data_ptr<uint8_t>() + cam.numel());
  in.lidarSize = c.lidarSize;
  in.lidarBev.assign(size_t(c.lidarSize) * c.lidarSize, 0.0f);
  for (size_t i = 0; i < in.lidarBev.size(); i += 7) in.lidarBev[i] = 0.2f;
  in.status = {0, 1, 0, 0, 6.0f, 0.1f, 0.2f, 0.0f};
  runtime::PlanRequest req;
  req.k = 4;
  auto ra = pNew->plan(in, req), rb = pOld->plan(in, req);
  ASSERT_EQ(ra.trajectories.size(), rb.trajectories.size());
  EXPECT_EQ(ra.trajectories, rb.trajectories);
  EXPECT_EQ(ra.chosen, rb.chosen);
  for (float v : ra.trajectories) EXPECT_TRUE(std::isfinite(v));
}

TEST(Checkpoint, CraftedCodeCarryingCheckpointIsRefusedAndRunsNothing) {
#ifndef TD_PYTHON
  GTEST_SKIP() << "no Python with torch";
#else
  auto cfg = model::loadModelConfig("tiny");
  model::TrajDiff a(cfg);
  const auto v1 = tmpPath("evil_base.ckpt"), evil = tmpPath("evil.ckpt"), marker = tmpPath("evil_marker");
  fs::remove(v1), fs::remove(evil), fs::remove(marker);
  saveLegacyCheckpoint(v1, *a, cfg, 1);
  std::string out;
  ASSERT_EQ(runCommand(std::string(TD_PYTHON) + " " + kScripts + "craft_code_checkpoint.py " + v1 + " " + evil + " " + marker, &out), 0) << out;
  ASSERT_TRUE(fs::exists(evil));
  ASSERT_FALSE(fs::exists(marker));
  // The attack is real: TorchScript's loader (what checkpoints were read with) runs __setstate__.
  { auto m = torch::jit::load(evil); }
  ASSERT_TRUE(fs::exists(marker)) << "the crafted checkpoint did not run its code under torch::jit::load";
  fs::remove(marker);
  auto m = expectInputError([&] { runtime::readCheckpointInfo(evil); }, evil);
  EXPECT_NE(m.find("carries code"), std::string::npos) << m;
  EXPECT_NE(m.find("__setstate__"), std::string::npos) << m;
  model::TrajDiff b(cfg);
  expectInputError([&] { runtime::loadCheckpointWeights(evil, *b); }, evil);
  EXPECT_THROW(runtime::Planner::load(evil), InputError);
  EXPECT_FALSE(fs::exists(marker)) << "loading ran code from the checkpoint";
#endif
}

TEST(Checkpoint, PickleThatCallsOsSystemIsRefused) {
#ifndef TD_PYTHON
  GTEST_SKIP() << "no Python with torch";
#else
  const auto pt = tmpPath("evil_state_dict.pt"), marker = tmpPath("pickle_marker");
  fs::remove(pt), fs::remove(marker);
  std::string out;
  ASSERT_EQ(runCommand(std::string(TD_PYTHON) + " " + kScripts + "craft_pickle_state_dict.py " + pt + " " + marker, &out), 0) << out;
  model::EgoMlp mlp(model::loadModelConfig("tiny"));
  auto m = expectInputError([&] { runtime::loadPythonStateDict(pt, *mlp); }, pt);
  EXPECT_NE(m.find("refusing global 'posix.system'"), std::string::npos) << m;
  expectInputError([&] { runtime::readCheckpointInfo(pt); }, pt);
  EXPECT_FALSE(fs::exists(marker));
#endif
}
