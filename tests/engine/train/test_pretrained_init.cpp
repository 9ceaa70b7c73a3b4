// `train --init`: a torchvision-named ResNet34 state_dict (written here by Python torch) loads into the
// image encoder by its own key names; missing, unexpected and mismatched tensors are reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/model/backbone.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/pickle_fix.hpp"
#include "engine/train/pretrained_init.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {
std::string workDir() {
  const std::string d = std::string(TD_BINARY_DIR) + "/tests_tmp/pretrained_init";
  fs::create_directories(d);
  return d;
}

// Runs make_resnet_state_dict.py; returns the file.
std::string writeStateDict(const std::string& name, const std::string& args) {
  const std::string py = TD_TORCH_PYTHON;
  if (py.empty()) throw Error("no Python interpreter with torch was found at configure time (scripts/install-deps.sh)");
  const std::string out = workDir() + "/" + name;
  const std::string cmd = "'" + py + "' '" + std::string(TD_SOURCE_DIR) +
                          "/tests/engine/train/make_resnet_state_dict.py' '" + out + "' " + args + " 2>&1";
  if (std::system(cmd.c_str()) != 0) throw Error("failed: " + cmd);
  return out;
}

std::map<std::string, torch::Tensor> readDict(const std::string& file) {
  const std::string bytes = readFile(file);
  auto iv = runtime::loadTorchSavedDict(std::vector<char>(bytes.begin(), bytes.end()));
  std::map<std::string, torch::Tensor> out;
  for (const auto& kv : iv.toGenericDict()) out[kv.key().toStringRef()] = kv.value().toTensor();
  return out;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}
}  // namespace

TEST(PretrainedInit, ResNet34StateDictLoadsIntoThePaperImageEncoder) {
  // The paper backbone's image encoder is a ResNet34 (64/128/256/512, 3/4/6/3 blocks).
  const auto cfg = model::loadModelConfig("paper");
  model::ResNet enc(3, cfg.backbone);
  const std::string file = writeStateDict("resnet34.pt", "");
  const train::InitReport r = train::loadImageEncoderInit(file, *enc);
  // 36 convolutions' weights + 36 batch norms × 5 tensors = 216 tensors, all matched.
  EXPECT_EQ(r.encoderTensors, 216u);
  EXPECT_EQ(r.matched.size(), 216u);
  EXPECT_TRUE(r.missing.empty());
  ASSERT_EQ(r.unexpected.size(), 2u);
  EXPECT_TRUE(contains(r.unexpected, "fc.weight") && contains(r.unexpected, "fc.bias"));
  const auto want = readDict(file);
  const auto params = enc->named_parameters(true), buffers = enc->named_buffers(true);
  for (const char* name : {"conv1.weight", "layer1.0.conv1.weight", "layer2.0.downsample.0.weight", "layer4.2.bn2.weight"})
    EXPECT_TRUE(torch::equal(params[name], want.at(name))) << name;
  for (const char* name : {"bn1.running_mean", "layer3.5.bn1.running_var", "layer2.0.downsample.1.running_mean"})
    EXPECT_TRUE(torch::equal(buffers[name], want.at(name))) << name;
  EXPECT_EQ(buffers["bn1.num_batches_tracked"].item<int64_t>(), 12345);
  EXPECT_NE(train::describe(r).find("matched 216 of the image encoder's 216 tensors"), std::string::npos)
      << train::describe(r);
}

TEST(PretrainedInit, MissingUnexpectedAndWrappedNames) {
  // A small custom backbone with the ResNet widths but 1 block per stage, from a DataParallel-style
  // ResNet18 file ("module." on every key) without layer4: layer4 is missing, the second blocks and fc
  // unexpected.
  auto cfg = model::loadModelConfig("tiny");
  cfg.backbone.channels = {64, 128, 256, 512};
  cfg.backbone.blocks = {1, 1, 1, 1};
  cfg.backbone.stem = 64;
  torch::manual_seed(1);
  model::ResNet enc(3, cfg.backbone);
  const auto before = enc->named_parameters(true)["layer4.0.conv1.weight"].clone();
  const std::string file = writeStateDict("resnet18_wrapped.pt", "--blocks 2,2,2,2 --prefix module. --drop layer4");
  const train::InitReport r = train::loadImageEncoderInit(file, *enc);
  EXPECT_FALSE(r.missing.empty());
  for (const auto& m : r.missing) EXPECT_EQ(m.rfind("layer4.0.", 0), 0u) << m;
  EXPECT_TRUE(contains(r.unexpected, "layer1.1.conv1.weight"));
  EXPECT_TRUE(contains(r.unexpected, "fc.weight"));
  EXPECT_TRUE(contains(r.matched, "layer3.0.downsample.0.weight"));
  EXPECT_EQ(r.matched.size() + r.missing.size(), r.encoderTensors);
  // Missing tensors keep their initialisation.
  EXPECT_TRUE(torch::equal(enc->named_parameters(true)["layer4.0.conv1.weight"], before));
  EXPECT_TRUE(torch::equal(enc->named_parameters(true)["conv1.weight"], readDict(file).at("module.conv1.weight")));
}

TEST(PretrainedInit, WrongArchitectureAndBadFilesAreClearErrors) {
  // ResNet34 shapes into the tiny encoder (8/16/32/64 channels): the first shape mismatch is named.
  const auto tiny = model::loadModelConfig("tiny");
  model::ResNet enc(3, tiny.backbone);
  const std::string r34 = writeStateDict("resnet34_stem.pt", "--drop layer");  // ResNet34's stem and fc
  try {
    train::loadImageEncoderInit(r34, *enc);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find(r34), std::string::npos) << w;
    EXPECT_NE(w.find("conv1.weight' has shape [64, 3, 7, 7] in the file but the image encoder's is [8, 3, 7, 7]"),
              std::string::npos)
        << w;
  }
  // A file whose names are all foreign.
  const std::string foreign = writeStateDict("foreign.pt", "--prefix backbone.image. --channels 8,16,32,64 --stem 8 --blocks 1,1,1,1");
  try {
    train::loadImageEncoderInit(foreign, *enc);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no tensor name matches the image encoder"), std::string::npos) << e.what();
  }
  // Not a torch.save file at all.
  const std::string junk = workDir() + "/junk.pt";
  writeFileAtomic(junk, "this is not a zip");
  EXPECT_THROW(train::loadImageEncoderInit(junk, *enc), InputError);
  EXPECT_THROW(train::loadImageEncoderInit(workDir() + "/nope.pt", *enc), Error);
}
