// Data-scaling augmentations on ego poses (docs/model.md "Data scaling").
#include "engine/train/augment.hpp"

#include <cmath>
#include <string>

#include "engine/core/error.hpp"

namespace td::engine::train {

namespace {
constexpr int kKnots = data::kHistoryFrames + data::kTargetPoses;  // 12 poses, -1.5 .. 4.0 s
constexpr double kDt = 0.5;
constexpr double kFirstTime = -kDt * (data::kHistoryFrames - 1);

// The 12 knots with headings unwrapped so interpolation never crosses the ±pi seam.
std::array<Pose2, kKnots> knots(const EgoSample& s) {
  std::array<Pose2, kKnots> k;
  for (int i = 0; i < data::kHistoryFrames; ++i) k[size_t(i)] = s.history[size_t(i)];
  for (int i = 0; i < data::kTargetPoses; ++i) k[size_t(data::kHistoryFrames + i)] = s.target[size_t(i)];
  for (int i = 1; i < kKnots; ++i)
    k[size_t(i)].heading = k[size_t(i - 1)].heading + wrapAngle(k[size_t(i)].heading - k[size_t(i - 1)].heading);
  return k;
}

Pose2 interp(const std::array<Pose2, kKnots>& k, double time) {
  int j = static_cast<int>(std::floor((time - kFirstTime) / kDt));
  if (j < 0) j = 0;
  if (j > kKnots - 2) j = kKnots - 2;
  const double w = (time - (kFirstTime + j * kDt)) / kDt;
  const Pose2& a = k[size_t(j)];
  const Pose2& b = k[size_t(j + 1)];
  return {a.x + w * (b.x - a.x), a.y + w * (b.y - a.y), a.heading + w * (b.heading - a.heading)};
}

// |v| at time >= 0: the status speed at 0, the logged target speeds at 0.5 k, linear in between.
double speedAt(const EgoSample& s, double time) {
  const double v0 = std::hypot(s.status[4], s.status[5]);
  if (time <= 0) return v0;
  int j = static_cast<int>(std::floor(time / kDt));  // segment [j*dt, (j+1)*dt]
  if (j > data::kTargetPoses - 1) j = data::kTargetPoses - 1;
  const double a = j == 0 ? v0 : s.targetSpeeds[size_t(j - 1)];
  const double b = s.targetSpeeds[size_t(j)];
  const double w = (time - j * kDt) / kDt;
  return a + w * (b - a);
}

void rotate(float& x, float& y, double angle) {
  const double c = std::cos(angle), sn = std::sin(angle);
  const double nx = c * x - sn * y, ny = sn * x + c * y;
  x = static_cast<float>(nx), y = static_cast<float>(ny);
}
}  // namespace

void AugmentConfig::validate() const {
  auto prob = [](double p, const char* name) {
    if (!(p >= 0.0 && p <= 1.0)) throw UsageError(std::string(name) + " must be a probability in [0, 1]");
  };
  prob(resampleProb, "resample probability");
  prob(noiseProb, "noise-injection probability");
  if (!(maxTimeShift >= 0.0 && maxTimeShift <= 0.5))
    throw UsageError("resample time shift must be in [0, 0.5] s (the future must stay on the logged path)");
  if (!(lateralJitter >= 0.0) || !(headingJitter >= 0.0)) throw UsageError("resample jitters must be >= 0");
  if (!(noiseSigma >= 0.0)) throw UsageError("noise sigma must be >= 0");
}

Pose2 pathAt(const EgoSample& s, double time) { return interp(knots(s), time); }

EgoSample reanchor(const EgoSample& s, double timeShift, double lateral, double heading) {
  const auto k = knots(s);
  const Pose2 onPath = interp(k, timeShift);
  const Pose2 anchor = onPath.compose(Pose2(0.0, lateral, heading));
  EgoSample out = s;
  for (int i = 0; i < data::kHistoryFrames; ++i)
    out.history[size_t(i)] = anchor.relative(interp(k, timeShift + kFirstTime + kDt * i));
  for (int i = 0; i < data::kTargetPoses; ++i) {
    const double t = timeShift + kDt * (i + 1);
    out.target[size_t(i)] = anchor.relative(interp(k, t));
    out.targetSpeeds[size_t(i)] = speedAt(s, t);
  }
  // The status vectors were measured in the old frame at time 0: express them in the anchor's axes.
  rotate(out.status[4], out.status[5], -anchor.heading);
  rotate(out.status[6], out.status[7], -anchor.heading);
  return out;
}

EgoSample augment(const EgoSample& s, const AugmentConfig& cfg, Rng& rng, AugmentInfo* info) {
  AugmentInfo local;
  AugmentInfo& inf = info ? *info : local;
  inf = AugmentInfo{};
  EgoSample out = s;
  if (rng.uniform() < cfg.resampleProb) {
    inf.resampled = true;
    inf.timeShift = -cfg.maxTimeShift * rng.uniform();
    inf.lateral = rng.uniform(-cfg.lateralJitter, cfg.lateralJitter);
    inf.heading = rng.uniform(-cfg.headingJitter, cfg.headingJitter);
    inf.anchor = pathAt(s, inf.timeShift).compose(Pose2(0.0, inf.lateral, inf.heading));
    out = reanchor(s, inf.timeShift, inf.lateral, inf.heading);
  }
  if (rng.uniform() < cfg.noiseProb) {
    inf.noised = true;
    for (auto& p : out.target) {
      p.x += cfg.noiseSigma * rng.normal();
      p.y += cfg.noiseSigma * rng.normal();
    }
  }
  return out;
}

}  // namespace td::engine::train
