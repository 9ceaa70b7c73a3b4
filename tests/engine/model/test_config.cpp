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

TEST(Config, FieldsAddedLaterReadAsBeforeWhenAbsent) {
  // A config written before ego_status_condition and target.focal_reduction existed (every checkpoint
  // of earlier runs, the demo's) reads them as the behaviour it was trained with; the presets and
  // configs built in code have the new behaviour.
  nlohmann::json old = model::loadModelConfig("small");
  old.erase("ego_status_condition");
  old["target"].erase("focal_reduction");
  const auto c = old.get<model::ModelConfig>();
  EXPECT_FALSE(c.egoStatusCondition);
  EXPECT_EQ(c.target.focalReduction, "positives");
  nlohmann::json noTarget = old;
  noTarget.erase("target");
  EXPECT_EQ(noTarget.get<model::ModelConfig>().target.focalReduction, "positives");
  for (const char* name : {"paper", "small", "tiny"}) {
    const auto p = model::loadModelConfig(name);
    EXPECT_TRUE(p.egoStatusCondition) << name;
    EXPECT_EQ(p.target.focalReduction, "mean") << name;
  }
  const model::ModelConfig code;
  EXPECT_TRUE(code.egoStatusCondition);
  EXPECT_EQ(code.target.focalReduction, "mean");
  auto bad = model::loadModelConfig("tiny");
  bad.target.focalReduction = "median";
  EXPECT_THROW(bad.validate(), Error);
}

TEST(Config, EgoStatusConditionAddsNoParameters) {
  // The switch changes the condition's sum, not the module tree: both load the same checkpoints.
  auto on = model::loadModelConfig("tiny"), off = on;
  off.egoStatusCondition = false;
  std::vector<std::string> a, b;
  for (const auto& p : model::TrajDiff(on)->named_parameters()) a.push_back(p.key());
  for (const auto& p : model::TrajDiff(off)->named_parameters()) b.push_back(p.key());
  EXPECT_EQ(a, b);
}
