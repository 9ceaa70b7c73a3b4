// NAVSIM trajectory pipeline (navsim/evaluate/pdm_score.py): 8 ego-frame poses at 0.5 s -> global
// frame -> initial state prepended -> 41 reference poses at 0.1 s.
#pragma once
#include <string>
#include <vector>

#include "engine/core/se2.hpp"
#include "engine/eval/ego_state.hpp"
#include "engine/eval/pdm_scene.hpp"

namespace td::engine::eval {

constexpr int kNumTrajectoryPoses = 8;
constexpr double kTrajectoryInterval = 0.5;

// Throws InputError(source, ...) unless there are exactly 8 finite poses.
void validateTrajectory(const std::vector<Pose2>& poses, const std::string& source);

// The initial ego state as the simulator sees it: rear axle, vx, vy, ax, ay; steering 0 (§1).
EgoState initialEgoState(const EgoInitialState& ego);

// Reference §1 Pipeline steps 2-4: relative_to_absolute_poses from the rear axle, the initial pose
// prepended at t = 0, linear interpolation of x, y and angular interpolation (unwrapped) of the
// heading at 0.0, 0.1, ..., 4.0 s. Returns 41 global poses. Validates first.
std::vector<Pose2> referencePoses(const EgoInitialState& ego, const std::vector<Pose2>& poses,
                                  const std::string& source = "trajectory");

// Reads a trajectory JSON file: either [[x, y, heading] x 8] or {"poses": [...]} (ego frame).
// Throws InputError naming the file and the problem (not JSON, wrong length, non-number, NaN).
std::vector<Pose2> readTrajectoryJson(const std::string& path);

}  // namespace td::engine::eval
