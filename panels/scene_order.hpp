// The scene browser's filter and sort, as a pure function of the session's rows (tested alone).
#pragma once
#include <string>
#include <vector>

#include "studio/session.hpp"

namespace td::panels {

constexpr int kNumFailures = 6;
// none, NC=0, DAC=0, DDC=0, TTC=0, any failed
extern const char* const kFailureNames[kNumFailures];

struct SceneFilter {
  int split = 0;         // 0 all, 1 train, 2 val, 3 test
  std::string search;    // substring of token, log or scenario (case-insensitive)
  std::string scenario;  // "" any
  int failure = 0;       // index into kFailureNames; judged on checkpoint A (slot 0)
  int sort = 0;          // 0 dataset order, 1 score of A ascending, 2 (B - A) ascending
};

// Indices into `rows` that pass the filter, in sort order. Unscored scenes sort last, in dataset
// order; ties keep dataset order (stable).
std::vector<int> sceneOrder(const std::vector<td::studio::SceneRow>& rows, const SceneFilter& f);
// Header of model `m`'s score column in the scene browser, of `count` models: "PDMS", or "PDMS A",
// "PDMS B", ... (the letters the sort options use) when there are several.
std::string scoreColumnLabel(int m, int count);
// "NC DAC" for the sub-scores that are 0 (NC 0.5 counts as failed too: a collision happened).
std::string failedSubScores(const td::studio::SubScores& s);

}  // namespace td::panels
