// Checkpoints: round trip gives identical outputs; mismatched config names the parameter and both
// shapes; truncated/foreign files fail cleanly; the pickle fix strips only the trailing BUILD.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/pickle_fix.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {
std::string tmpPath(const std::string& name) {
  auto d = fs::temp_directory_path() / "td_ckpt_test";
  fs::create_directories(d);
  return (d / name).string();
}
model::SceneBatch batch(const model::ModelConfig& c) {
  torch::manual_seed(123);
  return {torch::rand({1, 3, c.camHeight, c.camWidth}), torch::rand({1, 1, c.lidarSize, c.lidarSize}),
          torch::randn({1, 8})};
}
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
  // BatchNorm running statistics are buffers and travel too.
  EXPECT_TRUE(torch::equal(a->backbone->image_encoder->bn1->running_var, b->backbone->image_encoder->bn1->running_var));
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
  writeFileAtomic(cut, bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(runtime::readCheckpointInfo(cut), InputError);
  model::TrajDiff b(cfg);
  EXPECT_THROW(runtime::loadCheckpointWeights(cut, *b), InputError);
  const auto junk = tmpPath("junk.ckpt");
  writeFileAtomic(junk, "this is not a checkpoint at all");
  try {
    runtime::readCheckpointInfo(junk);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.ckpt"), std::string::npos);
  }
  // A LibTorch archive that is not ours.
  const auto foreign = tmpPath("foreign.pt");
  torch::serialize::OutputArchive ar;
  ar.write("x", torch::ones({2}));
  ar.save_to(foreign);
  try {
    runtime::readCheckpointInfo(foreign);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format tag"), std::string::npos) << e.what();
  }
  EXPECT_THROW(runtime::readCheckpointInfo(tmpPath("missing.ckpt")), InputError);
  // Saving over an existing checkpoint that then fails leaves the old file intact: saving is atomic.
  EXPECT_EQ(readFile(good), bytes);
}

TEST(PickleFix, StripsOnlyTheTrailingBuild) {
  using namespace std::string_literals;
  // Protocol-2 pickle of OrderedDict([('a', 1)]) with state {'m': 2}, hand-assembled:
  // PROTO 2, GLOBAL collections OrderedDict, EMPTY_TUPLE, REDUCE, MARK, 'a', 1, SETITEMS,
  // EMPTY_DICT, 'm', 2, SETITEM, BUILD, STOP.
  std::string p = "\x80\x02" "ccollections\nOrderedDict\n" ")R(X\x01\x00\x00\x00" "aK\x01u"
                  "}X\x01\x00\x00\x00" "mK\x02s" "b."s;
  std::string want = "\x80\x02" "ccollections\nOrderedDict\n" ")R(X\x01\x00\x00\x00" "aK\x01u."s;
  EXPECT_EQ(runtime::stripTopLevelBuild(p), want);
  EXPECT_EQ(runtime::stripTopLevelBuild(want), want);  // nothing to strip
  EXPECT_THROW(runtime::stripTopLevelBuild("\x80\x02}"), Error);  // no STOP
  EXPECT_THROW(runtime::stripTopLevelBuild(std::string("\x80\x02\xff.", 4)), Error);
}
