// Data scaling (paper §4.4): trajectory resampling with initial-point variation and target-noise
// injection. Works on ego poses only (never annotations); torch-free. Defined in docs/model.md.
#pragma once
#include <array>

#include "engine/core/rng.hpp"
#include "engine/core/se2.hpp"
#include "engine/data/features.hpp"

namespace td::engine::train {

// The ego part of one training sample, in the current rear-axle frame (what the augmentations touch).
struct EgoSample {
  std::array<Pose2, data::kHistoryFrames> history;     // -1.5, -1.0, -0.5, 0 s (history[3] = identity)
  std::array<Pose2, data::kTargetPoses> target;        // 0.5 .. 4.0 s
  std::array<double, data::kTargetPoses> targetSpeeds{};  // |v| at each target pose (m/s)
  data::StatusFeature status{};                          // command one-hot(4), vx, vy, ax, ay
};

struct AugmentConfig {
  // Trajectory resampling with initial-point variation, applied with probability resampleProb.
  double resampleProb = 0.0;
  double maxTimeShift = 0.5;    // s: anchor time tau0 ~ U[-maxTimeShift, 0] on the logged path (<= 0.5)
  double lateralJitter = 0.5;   // m: anchor offset along the path's left normal ~ U[-l, l]
  double headingJitter = 0.05;  // rad: anchor heading offset ~ U[-h, h]
  // Noise injection (robustness mode): with probability noiseProb, N(0, noiseSigma^2) on x and y of
  // every target pose (headings untouched).
  double noiseProb = 0.0;
  double noiseSigma = 0.5;  // m
  // Throws UsageError naming the field when a value is out of range.
  void validate() const;
};

// What was done to one sample (for tests and statistics).
struct AugmentInfo {
  bool resampled = false, noised = false;
  double timeShift = 0.0, lateral = 0.0, heading = 0.0;  // the anchor jitter drawn
  Pose2 anchor;  // the new anchor in the old frame (identity when not resampled)
};

// The logged path as a function of time: piecewise-linear in (x, y, unwrapped heading) between the 12
// poses at -1.5 .. 4.0 s (0.5 s apart), linearly extrapolated outside.
Pose2 pathAt(const EgoSample& s, double time);

// Re-anchors the sample at A = path(tau0) ∘ (0, lateral, heading) and re-expresses the history and the
// future, resampled at tau0 + 0.5 k along the logged path, in A's frame; velocities and accelerations
// of the status are rotated into A's frame. tau0 in [-0.5, 0] keeps every future pose on the log.
EgoSample reanchor(const EgoSample& s, double timeShift, double lateral, double heading);

// Applies both augmentations with the draws taken from `rng` in a fixed order (u_resample, then, if
// resampled, tau0, lateral, heading; u_noise, then, if noised, 16 normals), so a sample's result
// depends only on the rng's seed.
EgoSample augment(const EgoSample& s, const AugmentConfig& cfg, Rng& rng, AugmentInfo* info = nullptr);

}  // namespace td::engine::train
