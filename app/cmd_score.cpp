// `trajdiff score`: scores one trajectory file on one scene (NAVSIM v1.1 PDMS) and prints every
// sub-score, the at-fault collision and the 41 simulated states.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/lib_eval.hpp"
#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_score.hpp"
#include "engine/eval/score_scene.hpp"
#include "engine/eval/trajectory.hpp"

namespace td::app {
namespace eval = td::engine::eval;
namespace data = td::engine::data;

namespace {

constexpr const char* kScoreHelp =
    "usage: trajdiff score --data DIR --token T --trajectory FILE.json [--split NAME] [--json]\n"
    "  Scores one trajectory on scene T of the dataset DIR with the NAVSIM v1.1 PDM score\n"
    "  (docs/metrics.md): the poses are simulated with the LQR tracker + kinematic bicycle for\n"
    "  4 s, then NC, DAC, DDC, TTC, EP (normalised by PDM-Closed) and comfort are computed on the\n"
    "  41 simulated states. Prints every sub-score, the at-fault collision (track, object type,\n"
    "  collision type, time) if any, the TTC infraction if any, and the 41 states.\n"
    "\n"
    "  --data DIR          dataset folder (dataset.json, splits/, one folder per log)\n"
    "  --token T           scene token (16 hex characters, the current frame's token)\n"
    "  --trajectory FILE   the trajectory JSON (format below)\n"
    "  --split NAME        where to look for the token: train, val, test or all (default all)\n"
    "  --json              print one JSON object on stdout instead of the text report\n"
    "\n"
    "  Trajectory JSON: exactly 8 poses [x, y, heading] at t = 0.5, 1.0, ..., 4.0 s in the ego\n"
    "  frame of the scene's current frame (origin at the rear axle, x forward, y left, metres;\n"
    "  heading in radians, counter-clockwise), either as a bare array or as {\"poses\": [...]}:\n"
    "    [[5.0, 0.0, 0.0], [10.0, 0.0, 0.0], [15.0, 0.1, 0.01], [20.0, 0.2, 0.02],\n"
    "     [25.0, 0.3, 0.02], [30.0, 0.4, 0.02], [35.0, 0.5, 0.02], [40.0, 0.6, 0.02]]\n"
    "  Other numbers of poses, non-numbers, NaN or infinities are rejected.\n"
    "\n"
    "  Exit codes: 0 scored, 1 unknown token / unreadable or invalid trajectory / bad dataset,\n"
    "  2 bad command line.\n";

nlohmann::json collisionJson(const std::optional<eval::CollisionEvent>& c) {
  if (!c) return nullptr;
  return {{"track", c->trackId},
          {"object_type", eval::objectTypeName(c->objectType)},
          {"collision_type", eval::collisionTypeName(c->collisionType)},
          {"step", c->step},
          {"time_s", c->time}};
}

std::string collisionText(const std::optional<eval::CollisionEvent>& c) {
  if (!c) return "none";
  char buf[256];
  std::snprintf(buf, sizeof buf, "track %s (%s, %s) at t = %.1f s (step %d)", c->trackId.c_str(),
                eval::objectTypeName(c->objectType), eval::collisionTypeName(c->collisionType),
                c->time, c->step);
  return buf;
}

}  // namespace

int cmdScore(int argc, char** argv) {
  Args args(argc, argv, 1, {"json"});
  if (args.help()) {
    std::cout << kScoreHelp;
    return 0;
  }
  args.allowOnly({"data", "token", "trajectory", "split", "json"});
  if (!args.positional().empty())
    throw engine::UsageError("unexpected argument '" + args.positional().front() + "'");
  const std::string dir = args.require("data");
  const std::string token = args.require("token");
  const std::string trajFile = args.require("trajectory");
  const std::string split = args.get("split", "all");

  // Read the trajectory first: a bad file is reported without loading the dataset.
  const auto poses = eval::readTrajectoryJson(trajFile);
  const data::EvalSet set = data::EvalSet::open(dir, split);
  const long idx = set.find(token);
  if (idx < 0)
    throw engine::InputError(dir, "no scene with token '" + token + "' in split " + split);
  const data::Scene& scene = set.scene(static_cast<size_t>(idx));
  const auto cache = eval::sceneMetricCache(scene);
  const eval::PdmResult r = eval::scoreTrajectory(*cache, poses, trajFile);
  const std::array<double, kNumMetricColumns> metrics = {r.noAtFaultCollision,
                                                         r.drivableAreaCompliance,
                                                         r.drivingDirectionCompliance,
                                                         r.timeToCollision,
                                                         r.egoProgress,
                                                         r.comfort,
                                                         r.score};

  if (args.has("json")) {
    nlohmann::json j;
    j["token"] = token;
    j["log_name"] = scene.log->name;
    j["scenario_type"] = scene.log->scenario;
    j["trajectory"] = trajFile;
    for (int i = 0; i < kNumMetricColumns; ++i) j[kMetricColumns[i]] = metrics[i];
    j["raw_progress_m"] = r.rawProgress;
    j["pdm_closed_progress_m"] = r.pdmRawProgress;
    for (int c = 0; c < eval::kNumComfortChecks; ++c)
      j["comfort_checks"][eval::comfortCheckName(c)] = r.comfortChecks[c];
    j["at_fault_collision"] = collisionJson(r.atFaultCollision);
    j["ttc_infraction"] = collisionJson(r.ttcInfraction);
    j["states"] = nlohmann::json::array();
    for (size_t k = 0; k < r.states.size(); ++k) {
      const eval::EgoState& s = r.states[k];
      j["states"].push_back({{"t", 0.1 * static_cast<double>(k)},
                             {"x", s.x},
                             {"y", s.y},
                             {"heading", s.heading},
                             {"vx", s.vx},
                             {"vy", s.vy},
                             {"ax", s.ax},
                             {"ay", s.ay},
                             {"steering_angle", s.steeringAngle}});
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }

  std::printf(
      "scene %s  (log %s, scenario %s)\ntrajectory %s\n\n", token.c_str(), scene.log->name.c_str(),
      scene.log->scenario.empty() ? "unknown" : scene.log->scenario.c_str(), trajFile.c_str());
  for (int i = 0; i < kNumMetricColumns; ++i) {
    std::printf("  %-32s %.4f", kMetricColumns[i], metrics[i]);
    if (i == 2) std::printf("   (weight 0 in v1.1)");
    if (i == 4)
      std::printf("   (raw progress %.3f m, PDM-Closed reference %.3f m)", r.rawProgress,
                  r.pdmRawProgress);
    if (i == 5) {
      std::printf("  ");
      for (int c = 0; c < eval::kNumComfortChecks; ++c)
        std::printf(" %s:%s", eval::comfortCheckName(c), r.comfortChecks[c] ? "ok" : "FAIL");
    }
    std::printf("\n");
  }
  std::printf("\nat-fault collision: %s\n", collisionText(r.atFaultCollision).c_str());
  std::printf("ttc infraction:     %s\n", collisionText(r.ttcInfraction).c_str());
  std::printf("\nsimulated states (rear axle, global frame; v, a in the ego frame):\n");
  std::printf(
      "  step     t          x          y   heading      vx      vy      ax      ay   steer\n");
  for (size_t k = 0; k < r.states.size(); ++k) {
    const eval::EgoState& s = r.states[k];
    std::printf("  %4zu  %4.1f %10.3f %10.3f %9.4f %7.3f %7.3f %7.3f %7.3f %7.4f\n", k,
                0.1 * static_cast<double>(k), s.x, s.y, s.heading, s.vx, s.vy, s.ax, s.ay,
                s.steeringAngle);
  }
  return 0;
}

}  // namespace td::app
