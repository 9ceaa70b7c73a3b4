// app/lib_eval: dropScenes keeps every per-scene vector of an outcome aligned when scenes are
// removed (several planners scored on one scene set, another planner failed on a scene).
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "app/lib_eval.hpp"

using namespace td::app;

namespace {

EvalRow row(const std::string& token, double score) {
  EvalRow r;
  r.token = token;
  r.scenarioType = "curve";
  r.metrics[kScoreColumn] = score;
  return r;
}

}  // namespace

TEST(EvalLib, DropScenesFiltersEverySelectionTheSpreadsAndTheSampleRows) {
  // Three scenes, K = 2; the job's selection is the oracle.
  EvalOutcome o;
  const std::vector<std::string> tokens{"a", "b", "c"};
  for (size_t i = 0; i < tokens.size(); ++i) {
    const double s0 = 0.1 * double(i + 1), s1 = 0.5 + 0.1 * double(i);
    o.bySelection["single"].push_back(row(tokens[i], s0));
    o.bySelection["oracle"].push_back(row(tokens[i], s1));
    o.bySelection["medoid"].push_back(row(tokens[i], s0));
    o.rows.push_back(row(tokens[i], s1));
    o.sampleScoreStd.push_back(double(i));
    o.sampleRows.push_back(row(tokens[i], s0));
    o.sampleRows.push_back(row(tokens[i], s1));
  }
  const std::set<std::string> failed{"b"};
  const auto gone = dropScenes(
      o, [&](const std::string& t) { return failed.count(t) > 0; }, 2);
  ASSERT_EQ(gone, std::vector<std::string>{"b"});
  ASSERT_EQ(o.rows.size(), 2u);
  EXPECT_EQ(o.rows[0].token, "a");
  EXPECT_EQ(o.rows[1].token, "c");
  for (const auto& [name, rows] : o.bySelection) {
    ASSERT_EQ(rows.size(), 2u) << name;
    EXPECT_EQ(rows[1].token, "c") << name;
  }
  ASSERT_EQ(o.sampleScoreStd.size(), 2u);
  EXPECT_EQ(o.sampleScoreStd[0], 0.0);
  EXPECT_EQ(o.sampleScoreStd[1], 2.0);  // scene c's
  ASSERT_EQ(o.sampleRows.size(), 4u);
  EXPECT_EQ(o.sampleRows[2].token, "c");
  EXPECT_DOUBLE_EQ(o.sampleRows[2].metrics[kScoreColumn], 0.3);
  EXPECT_DOUBLE_EQ(o.sampleRows[3].metrics[kScoreColumn], 0.7);
}

TEST(EvalLib, DropScenesWithOneSampleAndNothingToDrop) {
  EvalOutcome o;
  o.rows = {row("a", 1), row("b", 0)};
  o.bySelection["single"] = o.rows;
  EXPECT_TRUE(dropScenes(
                  o, [](const std::string&) { return false; }, 1)
                  .empty());
  EXPECT_EQ(o.rows.size(), 2u);
  EXPECT_EQ(dropScenes(
                o, [](const std::string& t) { return t == "a"; }, 1),
            std::vector<std::string>{"a"});
  ASSERT_EQ(o.bySelection["single"].size(), 1u);
  EXPECT_EQ(o.bySelection["single"][0].token, "b");
  EXPECT_TRUE(o.sampleScoreStd.empty());
}

TEST(EvalLib, DropScenesRejectsMisalignedSampleVectors) {
  EvalOutcome o;
  o.rows = {row("a", 1), row("b", 0)};
  o.bySelection["single"] = o.rows;
  o.sampleScoreStd = {0.1};  // one spread for two scenes
  EXPECT_THROW(dropScenes(
                   o, [](const std::string&) { return false; }, 2),
               std::exception);
}

TEST(EvalLib, SceneSeedIsFnv1aOfTheTokenMixedWithTheSeed) {
  // The per-scene noise of every evaluation in docs/results.md depends on these values: FNV-1a 64 of
  // the token, then splitmix64's finaliser of (hash ^ (seed + golden ratio)).
  auto expected = [](uint64_t h, uint64_t seed) {
    uint64_t z = h ^ (seed + 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  };
  EXPECT_EQ(sceneSeed("a", 0), expected(0xaf63dc4c8601ec8cull, 0));
  EXPECT_EQ(sceneSeed("foobar", 7), expected(0x85944171f73967e8ull, 7));
  EXPECT_NE(sceneSeed("a", 0), sceneSeed("a", 1));
}
