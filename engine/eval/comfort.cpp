// Savitzky-Golay weights and the six NAVSIM comfort checks.
#include "engine/eval/comfort.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <tuple>

#include "engine/core/error.hpp"

namespace td::engine::eval {

namespace {
// The polynomial basis (t - mid)^k at the window's positions; centred for conditioning, the fit is
// exact least squares either way.
Eigen::MatrixXd savgolBasis(int window, int polyOrder) {
  const double mid = 0.5 * (window - 1);
  Eigen::MatrixXd V(window, polyOrder + 1);
  for (int i = 0; i < window; ++i) {
    double p = 1.0;
    for (int k = 0; k <= polyOrder; ++k, p *= (i - mid)) V(i, k) = p;
  }
  return V;
}
// The deriv-th derivative of the basis at position `at`, divided by delta^deriv.
Eigen::VectorXd savgolDerivative(int window, int polyOrder, int deriv, double delta, double at) {
  const double t = at - 0.5 * (window - 1);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(polyOrder + 1);
  for (int k = deriv; k <= polyOrder; ++k) {
    double c = 1.0;
    for (int r = 0; r < deriv; ++r) c *= (k - r);
    e(k) = c * std::pow(t, k - deriv) / std::pow(delta, deriv);
  }
  return e;
}
}  // namespace

Eigen::VectorXd savgolWeights(int window, int polyOrder, int deriv, double delta, double at) {
  const Eigen::MatrixXd V = savgolBasis(window, polyOrder);
  // w^T x = e^T (V^T V)^{-1} V^T x
  const Eigen::MatrixXd vtv = V.transpose() * V;
  return V * vtv.ldlt().solve(savgolDerivative(window, polyOrder, deriv, delta, at));
}

SavitzkyGolay::SavitzkyGolay(int length, int window, int polyOrder, int deriv, double delta) {
  if (window > length) throw Error("Savitzky-Golay window longer than the signal");
  if (polyOrder >= window) throw Error("Savitzky-Golay polynomial order must be below the window");
  m_weights = Eigen::MatrixXd::Zero(length, length);
  const int half = window / 2;
  // scipy savgol_coeffs: pos = half for odd windows, half - 0.5 for even ones; convolve1d aligns
  // output i with inputs i - (window-1)/2 .. i + window/2.
  const double pos = (window % 2 == 1) ? half : half - 0.5;
  const int before = (window - 1) / 2;
  const Eigen::VectorXd interior = savgolWeights(window, polyOrder, deriv, delta, pos);
  m_window = window;
  m_first.assign(length, 0);
  for (int i = half; i < length - half; ++i) {
    m_weights.block(i, i - before, 1, window) = interior.transpose();
    m_first[i] = i - before;
  }
  for (int i = 0; i < half; ++i)
    m_weights.block(i, 0, 1, window) =
        savgolWeights(window, polyOrder, deriv, delta, i).transpose();
  for (int i = length - half; i < length; ++i) {
    m_weights.block(i, length - window, 1, window) =
        savgolWeights(window, polyOrder, deriv, delta, i - (length - window)).transpose();
    m_first[i] = length - window;
  }
  if (window == length) {
    // Every row is the one fit over the whole signal, evaluated at position i.
    const Eigen::MatrixXd V = savgolBasis(window, polyOrder);
    const Eigen::MatrixXd vtv = V.transpose() * V;
    m_fit = vtv.ldlt().solve(V.transpose());
    m_eval.resize(length, polyOrder + 1);
    for (int i = 0; i < length; ++i)
      m_eval.row(i) = savgolDerivative(window, polyOrder, deriv, delta, i).transpose();
  }
}

Eigen::VectorXd SavitzkyGolay::apply(const Eigen::VectorXd& x) const {
  const Eigen::Index n = m_weights.rows();
  if (x.size() != m_weights.cols()) throw Error("Savitzky-Golay filter applied to a signal of another length");
  if (m_fit.size() > 0) return m_eval * (m_fit * x);
  Eigen::VectorXd out(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double* w = m_weights.data() + i;  // column-major: row i steps by n
    double sum = 0.0;
    for (int k = m_first[i], e = m_first[i] + m_window; k < e; ++k) sum += w[k * n] * x(k);
    out(i) = sum;
  }
  return out;
}

const char* comfortCheckName(int check) {
  static const char* names[] = {"lon_accel", "lat_accel", "jerk_magnitude",
                                "lon_jerk",  "yaw_accel", "yaw_rate"};
  return names[check];
}

namespace {
// Filters are cached per configuration and thread: the scorer always uses the same few.
const SavitzkyGolay& cachedFilter(int length, int window, int poly, int deriv, double delta) {
  thread_local std::map<std::tuple<int, int, int, int, double>, SavitzkyGolay> cache;
  const auto key = std::make_tuple(length, window, poly, deriv, delta);
  auto it = cache.find(key);
  if (it == cache.end())
    it = cache.emplace(key, SavitzkyGolay(length, window, poly, deriv, delta)).first;
  return it->second;
}

Eigen::VectorXd round8(Eigen::VectorXd v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = std::round(v(i) * 1e8) / 1e8;
  return v;
}

bool within(const Eigen::VectorXd& v, double lo, double hi) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!(v(i) > lo && v(i) < hi)) return false;
  }
  return true;
}
}  // namespace

ComfortSignals comfortSignals(const std::vector<EgoState>& states, double dt) {
  const int n = static_cast<int>(states.size());
  Eigen::VectorXd ax(n), ay(n), mag(n), heading(n);
  for (int i = 0; i < n; ++i) {
    ax(i) = states[i].ax;
    ay(i) = states[i].ay;
    mag(i) = std::hypot(states[i].ax, states[i].ay);
    heading(i) = states[i].heading;
  }
  for (int i = 1; i < n; ++i)
    heading(i) = heading(i - 1) + wrapAngle(heading(i) - heading(i - 1));  // unwrap
  ComfortSignals s;
  // _extract_ego_acceleration with window_length = n_time, poly 2.
  const auto& accelFull = cachedFilter(n, n, 2, 0, 1.0);
  s.lonAccel = round8(accelFull.apply(ax));
  s.latAccel = round8(accelFull.apply(ay));
  // _extract_ego_jerk: acceleration with the default window 8 (poly 2), rounded, then the first
  // derivative with window min(n_time, 41) = 41, poly 2, delta = dt.
  const int w8 = std::min(8, n);
  const auto& accel8 = cachedFilter(n, w8, 2, 0, 1.0);
  const auto& jerk = cachedFilter(n, n, 2, 1, dt);
  s.magJerk = round8(jerk.apply(round8(accel8.apply(mag))));
  s.lonJerk = round8(jerk.apply(round8(accel8.apply(ax))));
  // _extract_ego_yaw_rate: _approximate_derivatives with its default window 5 (the window argument
  // is not forwarded), poly 2 (rate) and poly 3 / second derivative (acceleration).
  const int w5 = std::min(5, n);
  s.yawRate = round8(cachedFilter(n, w5, 2, 1, dt).apply(heading));
  s.yawAccel = round8(cachedFilter(n, w5, 3, 2, dt).apply(heading));
  return s;
}

std::array<bool, kNumComfortChecks> comfortChecks(const std::vector<EgoState>& states, double dt) {
  const ComfortSignals s = comfortSignals(states, dt);
  std::array<bool, kNumComfortChecks> ok{};
  ok[kLonAccel] = within(s.lonAccel, kMinLonAccel, kMaxLonAccel);
  ok[kLatAccel] = within(s.latAccel, -kMaxAbsLatAccel, kMaxAbsLatAccel);
  ok[kMagJerk] = within(s.magJerk, -kMaxAbsMagJerk, kMaxAbsMagJerk);
  ok[kLonJerk] = within(s.lonJerk, -kMaxAbsLonJerk, kMaxAbsLonJerk);
  ok[kYawAccel] = within(s.yawAccel, -kMaxAbsYawAccel, kMaxAbsYawAccel);
  ok[kYawRate] = within(s.yawRate, -kMaxAbsYawRate, kMaxAbsYawRate);
  return ok;
}

}  // namespace td::engine::eval
