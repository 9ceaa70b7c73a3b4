// ModelConfig::validate and the JSON reader: every field is range-checked before any arithmetic (a 0
// divisor used to raise SIGFPE), and the error names the file and the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/model/config.hpp"

using namespace td::engine;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
std::string writeConfig(const std::string& name, const json& j) {
  const auto dir = fs::path(TD_BINARY_DIR) / "test_out" / "config_validate";
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  writeFileAtomic(path, j.dump());
  return path;
}

// Loads `j` from a file and expects an InputError naming the file and `field`.
void expectRefused(const std::string& caseName, const json& j, const std::string& field) {
  const std::string path = writeConfig(caseName + ".json", j);
  try {
    model::loadModelConfig(path);
    ADD_FAILURE() << caseName << ": accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;
    EXPECT_NE(m.find("'" + field + "'"), std::string::npos) << caseName << ": " << m;
  } catch (const std::exception& e) {
    ADD_FAILURE() << caseName << ": not an InputError: " << e.what();
  }
}

json tiny() { return json(model::loadModelConfig("tiny")); }
}  // namespace

TEST(ConfigValidate, PresetsPass) {
  for (const char* name : {"paper", "small", "tiny"}) EXPECT_NO_THROW(model::loadModelConfig(name).validate());
}

TEST(ConfigValidate, ZeroDivisorsAreErrorsNotSigfpe) {
  json j = tiny();
  j["heads"] = 0;
  expectRefused("heads0", j, "heads");
  j = tiny();
  j["backbone"]["gpt_heads"] = 0;
  expectRefused("gpt_heads0", j, "backbone.gpt_heads");
  j = tiny();
  j["heatmap_downsample"] = 0;
  expectRefused("downsample0", j, "heatmap_downsample");
  // validate() on a config built in code, with no JSON in between.
  auto c = model::loadModelConfig("tiny");
  c.heads = 0;
  EXPECT_THROW(c.validate(), Error);
  c = model::loadModelConfig("tiny");
  c.heatmapDownsample = 0;
  EXPECT_THROW(c.validate(), Error);
  c = model::loadModelConfig("tiny");
  c.backbone.gptHeads = 0;
  EXPECT_THROW(c.validate(), Error);
}

TEST(ConfigValidate, AbsurdSizesAndValues) {
  struct Case {
    const char* name;
    std::function<void(json&)> edit;
    const char* field;
  };
  const std::vector<Case> cases = {
      {"d_model_1e9", [](json& j) { j["d_model"] = 1000000000; }, "d_model"},
      {"d_model_float_1e9", [](json& j) { j["d_model"] = 1e9; }, "d_model"},
      {"d_model_1e99", [](json& j) { j["d_model"] = 1e99; }, "d_model"},
      {"d_model_3e9", [](json& j) { j["d_model"] = 3000000000LL; }, "d_model"},
      {"d_model_fraction", [](json& j) { j["d_model"] = 32.5; }, "d_model"},
      {"d_model_string", [](json& j) { j["d_model"] = "32"; }, "d_model"},
      {"d_model_not_divisible", [](json& j) { j["d_model"] = 30; }, "d_model"},
      {"negative_bev", [](json& j) { j["bev_size"] = -16; }, "bev_size"},
      {"negative_stem", [](json& j) { j["backbone"]["stem"] = -8; }, "backbone.stem"},
      {"negative_channel", [](json& j) { j["backbone"]["channels"][2] = -32; }, "backbone.channels[2]"},
      {"channel_not_divisible", [](json& j) { j["backbone"]["channels"][1] = 15; }, "backbone.channels[1]"},
      {"three_stages", [](json& j) { j["backbone"]["blocks"] = {1, 1, 1}; }, "backbone.blocks"},
      {"ffn_mult0", [](json& j) { j["ffn_mult"] = 0; }, "ffn_mult"},
      {"cam_not_32", [](json& j) { j["cam_width"] = 100; }, "cam_width"},
      {"lidar0", [](json& j) { j["lidar_size"] = 0; }, "lidar_size"},
      {"lidar_range_neg", [](json& j) { j["lidar_range"] = -3.0; }, "lidar_range"},
      {"bev_not_multiple", [](json& j) { j["bev_size"] = 18; }, "bev_size"},
      {"num_poses0", [](json& j) { j["num_poses"] = 0; }, "num_poses"},
      {"dit_depth0", [](json& j) { j["dit_depth"] = 0; }, "dit_depth"},
      {"queries_huge", [](json& j) { j["qformer_queries"] = 100000000; }, "qformer_queries"},
      {"anchor0", [](json& j) { j["backbone"]["img_anchor"] = {0, 8}; }, "backbone.img_anchor[0]"},
      {"dropout1", [](json& j) { j["backbone"]["dropout"] = 1.0; }, "backbone.dropout"},
      {"beta_end5", [](json& j) { j["diffusion"]["beta_end"] = 5.0; }, "diffusion.beta_end"},
      {"beta_start0", [](json& j) { j["diffusion"]["beta_start"] = 0.0; }, "diffusion.beta_start"},
      {"beta_reversed", [](json& j) { j["diffusion"]["beta_start"] = 0.03; }, "diffusion.beta_end"},
      {"train_steps1", [](json& j) { j["diffusion"]["train_steps"] = 1; }, "diffusion.train_steps"},
      {"sample_steps_gt_train", [](json& j) { j["diffusion"]["sample_steps"] = 2000; }, "diffusion.sample_steps"},
      {"eta_neg", [](json& j) { j["diffusion"]["eta"] = -0.5; }, "diffusion.eta"},
      {"schedule", [](json& j) { j["diffusion"]["schedule"] = "exp"; }, "diffusion.schedule"},
      {"sigma_min0", [](json& j) { j["target"]["sigma_min"] = 0.0; }, "target.sigma_min"},
      {"w_bev_neg", [](json& j) { j["target"]["w_bev"] = -1.0; }, "target.w_bev"},
      {"status_dim", [](json& j) { j["status_dim"] = 9; }, "status_dim"},
      {"variant", [](json& j) { j["variant"] = "gpt"; }, "variant"},
      {"bool_as_int", [](json& j) { j["use_trajbev"] = 1; }, "use_trajbev"},
  };
  for (const auto& c : cases) {
    json j = tiny();
    c.edit(j);
    expectRefused(c.name, j, c.field);
  }
}

TEST(ConfigValidate, MalformedJsonNamesTheFile) {
  const std::string path = writeConfig("placeholder.json", json::object());
  writeFileAtomic(path, "{\"d_model\": 1e999}");  // number overflow in the parser
  try {
    model::loadModelConfig(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
  }
  writeFileAtomic(path, "[1, 2]");
  try {
    model::loadModelConfig(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("JSON object"), std::string::npos) << e.what();
  }
  writeFileAtomic(path, "{\"norm\": {\"x\": [5, \"a\"]}}");
  try {
    model::loadModelConfig(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("norm.x[1]"), std::string::npos) << e.what();
  }
}
