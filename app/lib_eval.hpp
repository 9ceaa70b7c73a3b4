// Shared by `trajdiff eval`, `trajdiff eval-merge` and the trainer's validation PDMS: per-scene result rows, the NAVSIM-named CSV,
// the summary (overall and per scenario type) as a table and as JSON, and --shard parsing.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

namespace td::engine::runtime {
class Planner;
struct PlanRequest;
}  // namespace td::engine::runtime

namespace td::app {

// One scored scene. The metric columns carry NAVSIM's pdm_score CSV names (run_pdm_score.py).
struct EvalRow {
  std::string token, logName, scenarioType;
  std::array<double, 7> metrics{};  // in kMetricColumns order
};

constexpr int kNumMetricColumns = 7;
extern const std::array<const char*, kNumMetricColumns> kMetricColumns;
// no_at_fault_collisions, drivable_area_compliance, driving_direction_compliance,
// time_to_collision_within_bound, ego_progress, comfort, score
constexpr int kScoreColumn = 6;

// Header line of the CSV, NAVSIM v1.1's run_pdm_score columns first: token,valid,
// no_at_fault_collisions,drivable_area_compliance,ego_progress,time_to_collision_within_bound,
// comfort,driving_direction_compliance,score, then ours: log_name,scenario_type.
std::string csvHeader();
// The whole CSV text: header + one line per row, metrics with 17 significant digits so that a
// merge of shards reproduces the unsharded means exactly.
std::string csvText(const std::vector<EvalRow>& rows);
// Parses a CSV written by csvText. Throws InputError(file, "line N: ...") on any problem.
std::vector<EvalRow> parseCsv(const std::string& text, const std::string& file);
// The per-sample CSV of `eval --samples-csv`: the columns of csvText with `sample` (0..K-1; sample 0
// is the single-sample protocol's plan) after the token, K rows a scene in `rows` order.
std::string samplesCsvText(const std::vector<EvalRow>& rows, int k);

// Means of every metric column over a group of rows.
struct GroupSummary {
  size_t scenes = 0;
  std::array<double, kNumMetricColumns> means{};
};
struct EvalSummary {
  GroupSummary overall;
  std::map<std::string, GroupSummary> perScenario;  // sorted by scenario type
};
EvalSummary summarize(const std::vector<EvalRow>& rows);

// Fixed-width table: one line for all scenes, then one per scenario type.
void printSummaryTable(std::ostream& os, const EvalSummary& s);
nlohmann::json summaryJson(const EvalSummary& s);

// "--shard i/n" with 0 <= i < n: scene j of the (limited) scene list belongs to shard j mod n.
struct Shard {
  int index = 0, count = 1;
  bool owns(size_t scene) const {
    return static_cast<int>(scene % static_cast<size_t>(count)) == index;
  }
};
// Throws UsageError on anything but two integers with 0 <= i < n.
Shard parseShard(const std::string& text);

enum class PlannerKind { Expert, ConstantVelocity, PdmClosed, Checkpoint };
// expert | constant-velocity | pdm-closed | ckpt; throws UsageError otherwise.
PlannerKind plannerKind(const std::string& name);

// The seed of a scene's sampling noise: a hash of its token and the run's --seed (FNV-1a 64 of the
// token, mixed with the seed by splitmix64). It depends on nothing else, so a scene plans the same
// samples whatever the split order, --limit, --shard or thread count.
uint64_t sceneSeed(const std::string& token, uint64_t seed);

// Which of a checkpoint's K samples is scored (docs/metrics.md "Protocol"):
//   single  sample 0 of the scene's draw: the paper's protocol (Table 1; Table 5 "Rollout 1")
//   medoid  the sample closest to the others (summed L2 over waypoints): a departure, ours
//   oracle  the best of the K samples by PDMS (paper Table 5, best-of-K): privileged, it scores all K
enum class Selection { Single, Medoid, Oracle };
// single | medoid | oracle; throws UsageError otherwise.
Selection selection(const std::string& name);
const char* selectionName(Selection s);

// What a checkpoint sees in an evaluation (`eval --sensors`; docs/metrics.md "Sensor probes"): a
// diagnostic of how much of its score comes from the camera and LiDAR rather than the ego status.
//   Recorded  the scene's own camera and LiDAR: the evaluation proper
//   Blank     a black camera image and an empty LiDAR histogram; the ego status is the scene's
//   OtherLog  the camera and LiDAR of a scene of another log (the scene half the split away in split
//             order, or the next one after it from another log); the ego status is the scene's
enum class SensorProbe { Recorded, Blank, OtherLog };
// recorded | blank | other-log; throws UsageError otherwise.
SensorProbe sensorProbe(const std::string& name);
const char* sensorProbeName(SensorProbe p);

// One evaluation: a planner over (a shard of) a split.
struct EvalJob {
  std::string dataDir, split;
  std::string plannerName = "ckpt";           // as plannerKind() reads it
  const engine::runtime::Planner* planner = nullptr;  // for ckpt
  // For ckpt (k, steps, eta, precision). Its seed is replaced per scene by sceneSeed(token, seed), and
  // each sample draws its own noise (PlanRequest::perSampleNoise), so sample 0 of a K-sample plan is
  // the K = 1 plan of the same scene.
  const engine::runtime::PlanRequest* request = nullptr;
  uint64_t seed = 0;
  size_t limit = 0;                           // only the first `limit` scenes (0: all), before sharding
  Shard shard;
  bool progress = true;
  // ckpt: which of the K samples gives the rows. With K > 1 every sample is scored and the other
  // selections are kept too (EvalOutcome::bySelection).
  Selection select = Selection::Single;
  SensorProbe sensors = SensorProbe::Recorded;  // ckpt only
  // false (default): a scene whose log, sensor files or scorer input cannot be read, or that the planner
  // fails on, is reported in EvalOutcome::skipped and the rest is scored (NAVSIM run_pdm_score's
  // per-token isolation). true: the first such scene aborts the evaluation (Error naming it).
  bool strict = false;
  // ckpt with K > 1: keep every sample's row in EvalOutcome::sampleRows (`eval --samples-csv`).
  bool keepSamples = false;
};
// A scene left out of an evaluation: its token, the file at fault and the problem.
struct SkippedToken {
  std::string token, file, reason;
  bool sensors = false;  // a missing or undecodable camera / LiDAR file (else: log, scorer or planner)
};
struct EvalOutcome {
  std::vector<EvalRow> rows;  // the job's selection
  // ckpt: the rows of every selection computed for the same samples: "single" always, "medoid" and
  // "oracle" when K > 1 (each sample scored). Per scene oracle >= single and oracle >= medoid.
  std::map<std::string, std::vector<EvalRow>> bySelection;
  size_t scenesInShard = 0, skippedSensors = 0, skippedInvalid = 0;
  double planSeconds = 0;  // ckpt: wall time inside Planner::plan, summed over the scored scenes
  size_t plans = 0;
  std::vector<double> sampleScoreStd;  // K > 1: per scene, the standard deviation of the K samples' PDMS
  // K > 1: every sample's row, scene by scene in the order of `rows`, sample k of a scene at k (keepSamples).
  std::vector<EvalRow> sampleRows;
  // Every scene left out, in split order. Tokens of a log that cannot be read are reported by shard 0
  // only (they have no place in the scene order the shards divide).
  std::vector<SkippedToken> skipped;
};
// Scores every scene of the job (NAVSIM v1.1 PDM score). The scene set does not depend on the planner:
// every planner loads each scene's sensors and scorer input first, so a scene skipped for one planner
// is skipped, with the same reason, for all. Scenes that cannot be used are reported in `skipped`
// (job.strict: the first one throws). Unknown or duplicate split tokens are InputErrors naming the
// split file.
EvalOutcome runEval(const EvalJob& job);

// Removes the scenes that `drop` selects (by token) from everything the outcome holds per scene:
// `rows`, every selection's rows, `sampleScoreStd` (one a scene, in the order of the "single" rows)
// and `sampleRows` (k a scene, in the same order). Returns the dropped tokens in row order. Used when
// several planners are scored on one scene set and another planner failed on a scene.
std::vector<std::string> dropScenes(EvalOutcome& out,
                                    const std::function<bool(const std::string&)>& drop, int k);

}  // namespace td::app
