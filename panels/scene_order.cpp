// Scene browser filter and sort (see scene_order.hpp).
#include "panels/scene_order.hpp"

#include <algorithm>
#include <cctype>
#include <limits>

namespace td::panels {

const char* const kFailureNames[kNumFailures] = {
    "all outcomes", "NC = 0", "DAC = 0", "DDC = 0", "TTC = 0", "any sub-score failed"};

namespace {
std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
const td::studio::SceneEval* evalOf(const td::studio::SceneRow& r, int m) {
  if (m >= int(r.evals.size()) || !r.evals[size_t(m)].done || !r.evals[size_t(m)].error.empty())
    return nullptr;
  return &r.evals[size_t(m)];
}
}  // namespace

std::string failedSubScores(const td::studio::SubScores& s) {
  std::string out;
  auto add = [&](bool failed, const char* n) {
    if (failed) out += out.empty() ? n : std::string(" ") + n;
  };
  add(s.nc < 1.0, "NC");
  add(s.dac == 0.0, "DAC");
  add(s.ddc == 0.0, "DDC");
  add(s.ttc == 0.0, "TTC");
  return out;
}

std::vector<int> sceneOrder(const std::vector<td::studio::SceneRow>& rows, const SceneFilter& f) {
  static const char* kSplit[] = {"", "train", "val", "test"};
  const std::string needle = lower(f.search);
  std::vector<int> out;
  for (int i = 0; i < int(rows.size()); ++i) {
    const auto& r = rows[size_t(i)];
    if (f.split > 0 && f.split < 4 &&
        std::find(r.splits.begin(), r.splits.end(), kSplit[f.split]) == r.splits.end())
      continue;
    if (!f.scenario.empty() && r.scenario != f.scenario) continue;
    if (!needle.empty() && lower(r.token).find(needle) == std::string::npos &&
        lower(r.log).find(needle) == std::string::npos &&
        lower(r.scenario).find(needle) == std::string::npos)
      continue;
    if (f.failure > 0) {
      const auto* e = evalOf(r, 0);
      if (!e) continue;
      const auto& s = e->scores;
      const bool fail = f.failure == 1   ? s.nc == 0.0
                        : f.failure == 2 ? s.dac == 0.0
                        : f.failure == 3 ? s.ddc == 0.0
                        : f.failure == 4 ? s.ttc == 0.0
                                         : !failedSubScores(s).empty();
      if (!fail) continue;
    }
    out.push_back(i);
  }
  if (f.sort == 0) return out;
  const double kUnscored = std::numeric_limits<double>::infinity();
  auto key = [&](int i) {
    const auto* a = evalOf(rows[size_t(i)], 0);
    if (f.sort == 1) return a ? a->scores.score : kUnscored;
    const auto* b = evalOf(rows[size_t(i)], 1);
    return a && b ? b->scores.score - a->scores.score : kUnscored;
  };
  std::stable_sort(out.begin(), out.end(), [&](int x, int y) { return key(x) < key(y); });
  return out;
}

std::string scoreColumnLabel(int m, int count) {
  if (count <= 1) return "PDMS";
  return "PDMS " + (m < 26 ? std::string(1, char('A' + m)) : std::to_string(m + 1));
}

}  // namespace td::panels
