// Evaluation rows, CSV IO, summaries and shard parsing for `trajdiff eval` / `eval-merge`.
#include "app/lib_eval.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "engine/core/error.hpp"
#include "engine/core/hash.hpp"

namespace td::app {
using engine::InputError;
using engine::UsageError;

const std::array<const char*, kNumMetricColumns> kMetricColumns = {"no_at_fault_collisions",
                                                                   "drivable_area_compliance",
                                                                   "driving_direction_compliance",
                                                                   "time_to_collision_within_bound",
                                                                   "ego_progress",
                                                                   "comfort",
                                                                   "score"};

namespace {
// The CSV follows NAVSIM v1.1 run_pdm_score.py: token, valid, then the PDMResults fields in their
// dataclass order (navsim/common/dataclasses.py: no_at_fault_collisions, drivable_area_compliance,
// ego_progress, time_to_collision_within_bound, comfort, driving_direction_compliance, score); our
// log_name and scenario_type follow. kCsvOrder[k] is the kMetricColumns index of CSV metric k.
constexpr int kCsvOrder[kNumMetricColumns] = {0, 1, 4, 3, 5, 2, 6};

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// Tokens, log names and scenario types are identifiers; a comma or newline would break the CSV.
std::string checkedField(const std::string& s) {
  if (s.find_first_of(",\n\r\"") != std::string::npos)
    throw engine::Error("value '" + s +
                        "' cannot be written to the CSV (contains , \" or newline)");
  return s;
}

std::string shortName(int column) {
  static const char* kShort[] = {"NC", "DAC", "DDC", "TTC", "EP", "C", "PDMS"};
  return kShort[column];
}
}  // namespace

std::string csvHeader() {
  std::string h = "token,valid";
  for (int k = 0; k < kNumMetricColumns; ++k) h += std::string(",") + kMetricColumns[kCsvOrder[k]];
  return h + ",log_name,scenario_type";
}

std::string csvText(const std::vector<EvalRow>& rows) {
  std::ostringstream os;
  os << csvHeader() << "\n";
  os << std::setprecision(17);
  for (const EvalRow& r : rows) {
    // Every written row was scored (NAVSIM writes valid = False for a failed token; ours are left
    // out and reported instead).
    os << checkedField(r.token) << ",True";
    for (int k = 0; k < kNumMetricColumns; ++k) os << "," << r.metrics[kCsvOrder[k]];
    os << "," << checkedField(r.logName) << "," << checkedField(r.scenarioType) << "\n";
  }
  return os.str();
}

std::string samplesCsvText(const std::vector<EvalRow>& rows, int k) {
  if (k < 1 || rows.size() % size_t(k) != 0)
    throw engine::Error("samplesCsvText: " + std::to_string(rows.size()) + " rows are not K = " + std::to_string(k) +
                        " samples a scene");
  std::string header = csvHeader();
  header.insert(header.find(','), ",sample");
  std::ostringstream os;
  os << header << "\n" << std::setprecision(17);
  for (size_t i = 0; i < rows.size(); ++i) {
    const EvalRow& r = rows[i];
    os << checkedField(r.token) << "," << i % size_t(k) << ",True";
    for (int c = 0; c < kNumMetricColumns; ++c) os << "," << r.metrics[kCsvOrder[c]];
    os << "," << checkedField(r.logName) << "," << checkedField(r.scenarioType) << "\n";
  }
  return os.str();
}

std::vector<EvalRow> parseCsv(const std::string& text, const std::string& file) {
  std::istringstream is(text);
  std::string line;
  if (!std::getline(is, line)) throw InputError(file, "empty file (expected a CSV header)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != csvHeader())
    throw InputError(file,
                     "line 1: header is not the one `trajdiff eval` writes (" + csvHeader() + ")");
  std::vector<EvalRow> rows;
  int n = 1;
  while (std::getline(is, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto f = splitCsvLine(line);
    const size_t want = 4 + kNumMetricColumns;
    if (f.size() != want)
      throw InputError(file, "line " + std::to_string(n) + ": expected " + std::to_string(want) +
                                 " fields, got " + std::to_string(f.size()));
    EvalRow r;
    r.token = f[0];
    if (r.token.empty()) throw InputError(file, "line " + std::to_string(n) + ": empty token");
    if (f[1] != "True")
      throw InputError(file, "line " + std::to_string(n) + ": valid '" + f[1] +
                                 "' (only scored rows, valid = True, can be merged)");
    for (int k = 0; k < kNumMetricColumns; ++k) {
      const int i = kCsvOrder[k];
      const std::string& v = f[2 + static_cast<size_t>(k)];
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !std::isfinite(d))
        throw InputError(file, "line " + std::to_string(n) + ": " + kMetricColumns[i] + " '" + v +
                                   "' is not a finite number");
      r.metrics[static_cast<size_t>(i)] = d;
    }
    r.logName = f[2 + kNumMetricColumns];
    r.scenarioType = f[3 + kNumMetricColumns];
    rows.push_back(std::move(r));
  }
  return rows;
}

EvalSummary summarize(const std::vector<EvalRow>& rows) {
  EvalSummary s;
  auto add = [](GroupSummary& g, const EvalRow& r) {
    ++g.scenes;
    for (int i = 0; i < kNumMetricColumns; ++i) g.means[i] += r.metrics[i];
  };
  for (const EvalRow& r : rows) {
    add(s.overall, r);
    add(s.perScenario[r.scenarioType.empty() ? "unknown" : r.scenarioType], r);
  }
  auto finish = [](GroupSummary& g) {
    if (g.scenes == 0) return;
    for (double& m : g.means) m /= static_cast<double>(g.scenes);
  };
  finish(s.overall);
  for (auto& kv : s.perScenario) finish(kv.second);
  return s;
}

void printSummaryTable(std::ostream& os, const EvalSummary& s) {
  auto line = [&](const std::string& name, const GroupSummary& g) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%-20s %7zu", name.c_str(), g.scenes);
    os << buf;
    for (int i = 0; i < kNumMetricColumns; ++i) {
      std::snprintf(buf, sizeof buf, " %7.4f", g.means[i]);
      os << buf;
    }
    os << "\n";
  };
  char buf[64];
  std::snprintf(buf, sizeof buf, "%-20s %7s", "scenario_type", "scenes");
  os << buf;
  for (int i = 0; i < kNumMetricColumns; ++i) {
    std::snprintf(buf, sizeof buf, " %7s", shortName(i).c_str());
    os << buf;
  }
  os << "\n";
  line("all", s.overall);
  for (const auto& kv : s.perScenario) line(kv.first, kv.second);
}

nlohmann::json summaryJson(const EvalSummary& s) {
  auto group = [](const GroupSummary& g) {
    nlohmann::json j;
    j["scenes"] = g.scenes;
    for (int i = 0; i < kNumMetricColumns; ++i) j[kMetricColumns[i]] = g.means[i];
    return j;
  };
  nlohmann::json j;
  j["overall"] = group(s.overall);
  j["per_scenario_type"] = nlohmann::json::object();
  for (const auto& kv : s.perScenario) j["per_scenario_type"][kv.first] = group(kv.second);
  return j;
}

uint64_t sceneSeed(const std::string& token, uint64_t seed) {
  engine::Fnv1a fnv;
  fnv.text(token);
  uint64_t z = fnv.h ^ (seed + 0x9E3779B97F4A7C15ULL);  // splitmix64 finaliser
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

Selection selection(const std::string& name) {
  if (name == "single") return Selection::Single;
  if (name == "medoid") return Selection::Medoid;
  if (name == "oracle") return Selection::Oracle;
  if (name == "chosen") throw UsageError("--select chosen is now --select medoid (the default is single)");
  throw UsageError("--select must be single, medoid or oracle, got '" + name + "'");
}

SensorProbe sensorProbe(const std::string& name) {
  if (name == "recorded") return SensorProbe::Recorded;
  if (name == "blank") return SensorProbe::Blank;
  if (name == "other-log") return SensorProbe::OtherLog;
  throw UsageError("--sensors must be recorded, blank or other-log, got '" + name + "'");
}

const char* sensorProbeName(SensorProbe p) {
  switch (p) {
    case SensorProbe::Recorded: return "recorded";
    case SensorProbe::Blank: return "blank";
    default: return "other-log";
  }
}

const char* selectionName(Selection s) {
  switch (s) {
    case Selection::Single: return "single";
    case Selection::Medoid: return "medoid";
    default: return "oracle";
  }
}

Shard parseShard(const std::string& text) {
  const auto slash = text.find('/');
  auto parse = [&](const std::string& v, int& out) {
    char* end = nullptr;
    const long r = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end || r < 0 || r > 1000000) return false;
    out = static_cast<int>(r);
    return true;
  };
  Shard s;
  if (slash == std::string::npos || !parse(text.substr(0, slash), s.index) ||
      !parse(text.substr(slash + 1), s.count) || s.count < 1 || s.index >= s.count)
    throw UsageError("--shard expects i/n with 0 <= i < n (e.g. 0/4), got '" + text + "'");
  return s;
}

}  // namespace td::app
