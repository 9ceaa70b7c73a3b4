// Presets load, round-trip through JSON, and the paper preset has the paper's size (60-70 M).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "engine/core/error.hpp"
#include "engine/model/trajdiff.hpp"

using namespace td::engine;

TEST(Config, PresetsLoadAndRoundTrip) {
  for (const char* name : {"paper", "small", "tiny"}) {
    auto c = model::loadModelConfig(name);
    EXPECT_EQ(c.name, name);
    nlohmann::json j = c;
    auto back = j.get<model::ModelConfig>();
    EXPECT_EQ(nlohmann::json(back).dump(), j.dump());
  }
}

TEST(Config, UnknownKeyAndBadValuesAreClearErrors) {
  nlohmann::json j = model::loadModelConfig("tiny");
  j["dit_detph"] = 3;
  try {
    j.get<model::ModelConfig>();
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dit_detph"), std::string::npos);
  }
  auto c = model::loadModelConfig("tiny");
  c.dModel = 30;  // not divisible by 4 heads
  EXPECT_THROW(c.validate(), Error);
  EXPECT_THROW(model::loadModelConfig("no_such_preset"), InputError);
}

TEST(Config, PaperPresetHasPaperSize) {
  auto c = model::loadModelConfig("paper");
  auto br = model::parameterBreakdown(*model::TrajDiff(c));
  // The paper reports 65 M parameters; the issue asks for 60-70 M.
  EXPECT_GE(br["total"], 60'000'000);
  EXPECT_LE(br["total"], 70'000'000);
  // Transfuser's two ResNet34 trunks dominate (about 21 M each).
  EXPECT_GT(br["backbone.image_encoder"], 20'000'000);
  EXPECT_GT(br["backbone.lidar_encoder"], 20'000'000);
}
