// `trajdiff eval` (PDMS of a planner over a split, shardable) and `trajdiff eval-merge` (joins the
// shards' CSVs and recomputes the summary).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <unordered_map>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/lib_eval.hpp"
#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/progress.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_closed.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/trajectory.hpp"
#include "engine/runtime/plan_input.hpp"
#include "engine/runtime/planner.hpp"

namespace td::app {
namespace eval = td::engine::eval;
namespace data = td::engine::data;
using engine::Pose2;
using engine::UsageError;

namespace {

constexpr const char* kEvalHelp =
    "usage: trajdiff eval --data DIR --split NAME --planner P --csv OUT.csv [--json OUT.json]\n"
    "                     [--ckpt FILE [--select single|medoid|oracle] [--k K] [--steps S]\n"
    "                      [--seed N] [--device cpu] [--precision fp32|bf16]\n"
    "                      [--clip-sample C] [--noise-scale S] [--sensors recorded|blank|other-log]]\n"
    "                     [--samples-csv FILE] [--shard i/n] [--limit N] [--quiet]\n"
    "  Scores a planner on every scene of a split with the NAVSIM v1.1 PDM score\n"
    "  (docs/metrics.md) and writes one CSV row per scene with NAVSIM's column names:\n"
    "    token, valid, no_at_fault_collisions, drivable_area_compliance, ego_progress,\n"
    "    time_to_collision_within_bound, comfort, driving_direction_compliance, score (NAVSIM v1.1\n"
    "    run_pdm_score order; scripts/pdm_csv_diff.py compares with NAVSIM's CSV), log_name,\n"
    "    scenario_type\n"
    "  The summary (mean of every column, over all scenes and per scenario type) is printed as a\n"
    "  table on stdout and, with --json, written as JSON. Progress goes to stderr.\n"
    "\n"
    "  --planner P   (repeatable, or P1,P2: each planner is scored on the same scenes and writes\n"
    "                OUT_<planner>.csv / .json)\n"
    "                expert             the logged future of the scene (frames 4..11)\n"
    "                constant-velocity  NAVSIM's ConstantVelocityAgent (|v| t straight ahead)\n"
    "                pdm-closed         the PDM-Closed reference planner (privileged: uses the "
    "map)\n"
    "                ckpt               a TrajDiff checkpoint (--ckpt FILE; giving --ckpt implies "
    "it):\n"
    "                                   samples from the scene's camera, LiDAR and status\n"
    "  --select S    ckpt: which sample is scored (docs/metrics.md \"Protocol\"):\n"
    "                single  one sample per scene, the paper's protocol (Table 1, Table 5 \"Rollout\n"
    "                        1\"); the default, with --k 1\n"
    "                medoid  the medoid of K samples (default --k 10); a departure from the paper\n"
    "                oracle  the best of K samples by PDMS (best-of-K, paper Table 5; privileged)\n"
    "                With K > 1 every sample is scored and all three are reported (sample 0 is the\n"
    "                single sample; the JSON has each summary and the mean over scenes of the\n"
    "                standard deviation of the K samples' PDMS, overall and per scenario type).\n"
    "                The CSV holds the selected one.\n"
    "  --samples-csv FILE   ckpt with K > 1: every sample's row, the CSV's columns with `sample`\n"
    "                (0..K-1, 0 = the single sample) after the token: for studying the spread\n"
    "  --seed N      ckpt: the noise of a scene is seeded from its token and N (0), so a scene plans\n"
    "                the same samples whatever the split order, --limit or --shard; sample i of a\n"
    "                K-sample plan is the same for every K\n"
    "  --k K, --steps S, --device D   ckpt sampling: samples (see --select), DDIM steps (config),\n"
    "                device (cpu, cuda, cuda:N)\n"
    "  --clip-sample C   ckpt: clamp each step's predicted x0 to +-C in normalised units (0 = off;\n"
    "                default: the checkpoint's diffusion.clip_sample)\n"
    "  --noise-scale S   ckpt: draw x_T from N(0, S^2 I) (default: the checkpoint's\n"
    "                diffusion.noise_scale, 1 = the paper's sampler); S < 1 is a sampling\n"
    "                temperature, a departure from the paper, reported as such\n"
    "  --sensors P   ckpt: what the model sees, a probe of how much its score owes the sensors\n"
    "                (docs/metrics.md \"Sensor probes\"): recorded (default, the evaluation), blank\n"
    "                (black camera, empty LiDAR) or other-log (another log's camera and LiDAR);\n"
    "                the ego status is always the scene's own\n"
    "  --precision fp32|bf16   ckpt: float inference (default) or bfloat16 backbone and matrix\n"
    "                products (CPU only; faster, not bit-identical to fp32; docs/model.md)\n"
    "  --split NAME  train, val, test, all or a scene filter such as test.curated (trajdiff curate)\n"
    "  --limit N     only the first N scenes of the split (applied before sharding)\n"
    "  --shard i/n   only scenes j with j mod n = i (0 <= i < n); join the shards' CSVs with\n"
    "                `trajdiff eval-merge`\n"
    "  --quiet       no progress bar\n"
    "  --strict      stop at the first scene that cannot be used (default: report it and go on)\n"
    "  A scene whose log cannot be read, whose current-frame camera or LiDAR file is missing or\n"
    "  undecodable, that cannot be scored or that the planner fails on is skipped: its token, the\n"
    "  file at fault and the reason are listed on stdout and in the JSON (\"skipped\"), and the rest\n"
    "  is scored. Every planner loads the same inputs first, so all planners skip the same scenes.\n"
    "  A split token that is in no log, or listed twice, is an error naming the split file.\n"
    "  Files are written to a temporary name and renamed.\n";

constexpr const char* kMergeHelp =
    "usage: trajdiff eval-merge A.csv B.csv ... --csv OUT.csv [--json OUT.json]\n"
    "  Joins CSVs written by `trajdiff eval --shard i/n` (or any evals of disjoint scenes), "
    "checks\n"
    "  that no token appears twice, writes the joined CSV and recomputes the summary (table on\n"
    "  stdout, JSON with --json).\n";

// K > 1: the mean over scenes of the K samples' PDMS standard deviation, over all scenes and per
// scenario type. sampleScoreStd and the "single" selection's rows are pushed together, scene by scene.
struct SampleSpread {
  double overall = 0;
  std::map<std::string, double> byType;
};
SampleSpread sampleSpread(const EvalOutcome& out) {
  const std::vector<EvalRow>& single = out.bySelection.at("single");
  std::map<std::string, std::pair<double, size_t>> acc;
  double sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < out.sampleScoreStd.size() && i < single.size(); ++i) {
    const std::string& type = single[i].scenarioType;
    auto& a = acc[type.empty() ? std::string("unknown") : type];
    a.first += out.sampleScoreStd[i], ++a.second;
    sum += out.sampleScoreStd[i], ++n;
  }
  SampleSpread s;
  s.overall = n ? sum / double(n) : 0.0;
  for (const auto& [key, v] : acc) s.byType[key] = v.first / double(v.second);
  return s;
}

void writeSummaryJson(const std::string& path, nlohmann::json j, const EvalSummary& s) {
  j["summary"] = summaryJson(s);
  engine::writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace

int cmdEval(int argc, char** argv) {
  Args args(argc, argv, 1, {"quiet", "strict"});
  if (args.help()) {
    std::cout << kEvalHelp;
    return 0;
  }
  args.allowOnly({"data", "split", "planner", "ckpt", "k", "steps", "seed", "device", "precision", "csv", "json",
                  "clip-sample", "noise-scale", "sensors", "shard", "limit", "quiet", "select", "strict",
                  "samples-csv"});
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional().front() + "'");
  const std::string dir = args.require("data");
  const std::string split = args.require("split");
  const std::string csvPath = args.require("csv");
  if (!args.has("planner") && !args.has("ckpt")) throw UsageError("missing required --planner");
  // One or several planners (--planner a --planner b, or a,b); all of them are scored on one scene set.
  std::vector<std::string> plannerNames;
  for (const std::string& v : args.has("planner") ? args.getAll("planner") : std::vector<std::string>{"ckpt"}) {
    size_t at = 0;
    while (at <= v.size()) {
      const size_t comma = std::min(v.find(',', at), v.size());
      const std::string name = v.substr(at, comma - at);
      if (!name.empty()) {
        plannerKind(name);  // validates
        if (std::find(plannerNames.begin(), plannerNames.end(), name) != plannerNames.end())
          throw UsageError("--planner " + name + " is given twice");
        plannerNames.push_back(name);
      }
      at = comma + 1;
    }
  }
  if (plannerNames.empty()) throw UsageError("--planner needs a name");
  const bool anyCkpt = std::find(plannerNames.begin(), plannerNames.end(), "ckpt") != plannerNames.end();
  if (anyCkpt && !args.has("ckpt")) throw UsageError("--planner ckpt needs --ckpt FILE");
  if (!anyCkpt) {
    for (const char* f : {"ckpt", "k", "steps", "seed", "device", "precision", "select", "clip-sample", "noise-scale", "sensors",
                          "samples-csv"})
      if (args.has(f)) throw UsageError(std::string("--") + f + " only applies to --planner ckpt");
  }
  const Shard shard = parseShard(args.get("shard", "0/1"));
  const int limit = args.getInt("limit", -1);
  if (args.has("limit") && limit < 1) throw UsageError("--limit must be a positive integer");
  const Selection select = selection(args.get("select", "single"));
  const SensorProbe probe = sensorProbe(args.get("sensors", "recorded"));
  engine::runtime::PlanRequest req;
  req.k = args.getInt("k", select == Selection::Single ? 1 : 10);
  req.steps = args.getInt("steps", req.steps);
  if (req.k < 1) throw UsageError("--k must be >= 1");
  if (args.has("steps") && req.steps < 1) throw UsageError("--steps must be >= 1");
  const int seedArg = args.getInt("seed", 0);
  if (seedArg < 0) throw UsageError("--seed must be a non-negative integer");
  req.precision = args.getChoice("precision", engine::runtime::precisionNames(), "fp32");
  req.clipSample = args.getDouble("clip-sample", -1.0);
  if (args.has("clip-sample") && !(req.clipSample >= 0)) throw UsageError("--clip-sample must be >= 0 (0 = off)");
  req.noiseScale = args.getDouble("noise-scale", -1.0);
  if (args.has("noise-scale") && !(req.noiseScale > 0)) throw UsageError("--noise-scale must be > 0");
  if (args.has("samples-csv") && req.k < 2) throw UsageError("--samples-csv needs --k >= 2 samples");

  std::unique_ptr<engine::runtime::Planner> planner;
  if (anyCkpt) planner = engine::runtime::Planner::load(args.get("ckpt"), args.get("device", "cpu"));
  EvalJob job;
  job.dataDir = dir, job.split = split;
  job.request = &req;
  job.seed = static_cast<uint64_t>(seedArg);
  job.limit = limit > 0 ? static_cast<size_t>(limit) : 0;
  job.shard = shard;
  job.progress = !args.has("quiet");
  job.strict = args.has("strict");
  job.keepSamples = args.has("samples-csv");
  std::vector<EvalOutcome> outcomes;
  for (const std::string& name : plannerNames) {
    job.plannerName = name;
    const bool ckpt = plannerKind(name) == PlannerKind::Checkpoint;
    job.planner = ckpt ? planner.get() : nullptr;
    job.select = ckpt ? select : Selection::Single;
    job.sensors = ckpt ? probe : SensorProbe::Recorded;
    outcomes.push_back(runEval(job));
  }
  // Every planner on the same scene set: a scene that one planner skipped (a planner failure; data
  // problems already skip a scene for all) is dropped from the others' rows and reported there too.
  if (outcomes.size() > 1) {
    std::map<std::string, std::pair<std::string, SkippedToken>> anySkip;  // token -> (planner, why)
    for (size_t i = 0; i < outcomes.size(); ++i)
      for (const auto& t : outcomes[i].skipped) anySkip.emplace(t.token, std::make_pair(plannerNames[i], t));
    for (size_t i = 0; i < outcomes.size(); ++i) {
      EvalOutcome& o = outcomes[i];
      std::set<std::string> own;
      for (const auto& t : o.skipped) own.insert(t.token);
      const auto other = [&](const std::string& tok) { return !own.count(tok) && anySkip.count(tok); };
      const int k = plannerKind(plannerNames[i]) == PlannerKind::Checkpoint ? req.k : 1;
      for (const std::string& token : dropScenes(o, other, k)) {
        const auto& [by, why] = anySkip.at(token);
        SkippedToken t = why;
        t.reason = "skipped for planner " + by + " (all planners are scored on one scene set): " + t.reason;
        TD_WARN("scene " << t.token << " dropped for planner " << plannerNames[i] << ": " << t.reason);
        o.skipped.push_back(t);
        ++o.skippedInvalid;
      }
    }
  }

  for (size_t i = 0; i < plannerNames.size(); ++i) {
    const std::string& plannerName = plannerNames[i];
    const PlannerKind kind = plannerKind(plannerName);
    const EvalOutcome& out = outcomes[i];
    const std::vector<EvalRow>& rows = out.rows;
    const size_t skippedSensors = out.skippedSensors, skippedInvalid = out.skippedInvalid;
    // Several planners: one CSV (and JSON) each, the planner's name before the extension.
    auto outPath = [&](const std::string& path) {
      if (plannerNames.size() == 1) return path;
      const std::filesystem::path p(path);
      return (p.parent_path() / (p.stem().string() + "_" + plannerName + p.extension().string())).string();
    };
    const std::string csvFile = outPath(csvPath);
    engine::writeFileAtomic(csvFile, csvText(rows));
    if (kind == PlannerKind::Checkpoint && job.keepSamples)
      engine::writeFileAtomic(args.get("samples-csv"), samplesCsvText(out.sampleRows, req.k));
    const EvalSummary summary = summarize(rows);
    if (args.has("json")) {
      nlohmann::json j;
      j["planner"] = plannerName;
      if (kind == PlannerKind::Checkpoint)
        j["ckpt"] = {{"file", args.get("ckpt")},
                     {"k", req.k},
                     {"steps", req.steps},
                     {"seed", seedArg},
                     {"device", args.get("device", "cpu")},
                     {"precision", req.precision},
                     {"clip_sample", req.clipSample >= 0 ? req.clipSample : planner->config().diffusion.clipSample},
                     {"noise_scale", req.noiseScale > 0 ? req.noiseScale : planner->config().diffusion.noiseScale},
                     {"select", selectionName(select)},
                     {"sensors", sensorProbeName(probe)},
                     {"plans_per_second", out.planSeconds > 0 ? double(out.plans) / out.planSeconds : 0.0},
                     {"plan_ms_mean", out.plans > 0 ? 1000.0 * out.planSeconds / double(out.plans) : 0.0}};
      if (!out.sampleScoreStd.empty()) {
        const SampleSpread spread = sampleSpread(out);
        j["mean_sample_pdms_std"] = spread.overall;
        j["mean_sample_pdms_std_by_type"] = spread.byType;
      }
      if (!out.bySelection.empty()) {
        j["selections"] = nlohmann::json::object();
        for (const auto& [name, selRows] : out.bySelection) j["selections"][name] = summaryJson(summarize(selRows));
      }
      j["data"] = dir;
      j["split"] = split;
      j["shard"] = std::to_string(shard.index) + "/" + std::to_string(shard.count);
      j["limit"] = limit > 0 ? nlohmann::json(limit) : nlohmann::json(nullptr);
      j["scenes_in_shard"] = out.scenesInShard;
      j["scenes_scored"] = rows.size();
      j["skipped_missing_sensors"] = skippedSensors;
      j["skipped_unscoreable"] = skippedInvalid;
      nlohmann::json sk = nlohmann::json::array();
      for (const auto& t : out.skipped) sk.push_back({{"token", t.token}, {"file", t.file}, {"reason", t.reason}});
      j["skipped"] = sk;
      if (plannerNames.size() > 1) j["planners"] = plannerNames;
      j["csv"] = csvFile;
      writeSummaryJson(outPath(args.get("json")), j, summary);
    }
    std::cout << "planner " << plannerName << " on " << dir << " split " << split << " (shard "
              << shard.index << "/" << shard.count << "): " << rows.size() << " scenes scored, "
              << skippedSensors << " skipped (missing sensor files), " << skippedInvalid
              << " skipped (not scoreable)\n";
    for (const auto& t : out.skipped) std::cout << "  skipped " << t.token << "  " << t.file << ": " << t.reason << "\n";
    if (kind == PlannerKind::Checkpoint)
      std::cout << "select " << selectionName(select) << " (K = " << req.k << ")"
                << (select == Selection::Single ? ": one sample per scene, the paper's protocol\n"
                                                : ": a departure from the paper's single-sample protocol\n");
    if (kind == PlannerKind::Checkpoint && probe != SensorProbe::Recorded)
      std::cout << "sensors " << sensorProbeName(probe)
                << ": a probe, not the evaluation (the model sees "
                << (probe == SensorProbe::Blank ? "a black camera and an empty LiDAR" : "another log's camera and LiDAR")
                << ", its own ego status)\n";
    printSummaryTable(std::cout, summary);
    if (out.bySelection.size() > 1) {
      // The other selections over the same samples, one line each (overall means).
      for (const auto& [name, selRows] : out.bySelection) {
        const EvalSummary o = summarize(selRows);
        std::printf("%-8s PDMS %.4f  NC %.4f  DAC %.4f  EP %.4f%s\n", name.c_str(), o.overall.means[kScoreColumn],
                    o.overall.means[0], o.overall.means[1], o.overall.means[4],
                    name == selectionName(select) ? "  (the rows above)" : "");
      }
      if (!out.sampleScoreStd.empty()) {
        const SampleSpread spread = sampleSpread(out);
        std::printf("mean std of the %d samples' PDMS: %.4f (", req.k, spread.overall);
        const char* sep = "";
        for (const auto& [type, v] : spread.byType) std::printf("%s%s %.3f", sep, type.c_str(), v), sep = ", ";
        std::printf(")\n");
      }
      std::fflush(stdout);
    }
    if (rows.empty()) TD_WARN("no scene was scored by " << plannerName);
  }
  return 0;
}

int cmdEvalMerge(int argc, char** argv) {
  Args args(argc, argv, 1);
  if (args.help()) {
    std::cout << kMergeHelp;
    return 0;
  }
  args.allowOnly({"csv", "json"});
  const std::string out = args.require("csv");
  if (args.positional().empty()) throw UsageError("give at least one input CSV");
  std::vector<EvalRow> rows;
  std::unordered_map<std::string, std::string> seen;  // token -> file
  for (const std::string& file : args.positional()) {
    for (EvalRow& r : parseCsv(engine::readFile(file), file)) {
      const auto [it, fresh] = seen.emplace(r.token, file);
      if (!fresh)
        throw engine::InputError(
            file, "token " + r.token + " is already in " + it->second + " (overlapping shards?)");
      rows.push_back(std::move(r));
    }
  }
  engine::writeFileAtomic(out, csvText(rows));
  const EvalSummary summary = summarize(rows);
  if (args.has("json")) {
    nlohmann::json j;
    j["merged_from"] = args.positional();
    j["scenes_scored"] = rows.size();
    j["csv"] = out;
    writeSummaryJson(args.get("json"), j, summary);
  }
  std::cout << "merged " << args.positional().size() << " files: " << rows.size() << " scenes\n";
  printSummaryTable(std::cout, summary);
  return 0;
}

}  // namespace td::app
