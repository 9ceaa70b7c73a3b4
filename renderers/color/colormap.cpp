// Colormap tables: viridis/magma/turbo from OpenCV's copies of the matplotlib / Google tables,
// cool-warm computed with Moreland's Msh interpolation ("Diverging Color Maps for Scientific
// Visualization", ISVC 2009).
#include "renderers/color/colormap.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.hpp"
#include "engine/core/se2.hpp"

namespace td::render {
namespace {

using td::engine::kPi;
using Vec3 = Eigen::Vector3d;

std::array<Rgb8, 256> fromOpenCv(int cvMap) {
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
  cv::Mat bgr;
  cv::applyColorMap(ramp, bgr, cvMap);
  std::array<Rgb8, 256> t{};
  for (int i = 0; i < 256; ++i) {
    const cv::Vec3b p = bgr.at<cv::Vec3b>(0, i);
    t[i] = {p[2], p[1], p[0]};
  }
  return t;
}

// --- Moreland's Msh space: sRGB -> linear -> XYZ (D65) -> CIELAB -> (M, s, h) and back. ---
const Vec3 kWhite(0.95047, 1.0, 1.08883);

double toLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double toSrgb(double c) {
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
}
double labF(double t) {
  return t > 0.008856 ? std::cbrt(t) : 7.787 * t + 16.0 / 116.0;
}
double labFinv(double t) {
  return t > 0.206893 ? t * t * t : (t - 16.0 / 116.0) / 7.787;
}

Vec3 rgbToMsh(const Vec3& rgb) {
  const Vec3 l(toLinear(rgb.x()), toLinear(rgb.y()), toLinear(rgb.z()));
  const Vec3 xyz(0.4124 * l.x() + 0.3576 * l.y() + 0.1805 * l.z(),
                 0.2126 * l.x() + 0.7152 * l.y() + 0.0722 * l.z(),
                 0.0193 * l.x() + 0.1192 * l.y() + 0.9505 * l.z());
  const double fx = labF(xyz.x() / kWhite.x()), fy = labF(xyz.y() / kWhite.y()),
               fz = labF(xyz.z() / kWhite.z());
  const double L = 116 * fy - 16, a = 500 * (fx - fy), b = 200 * (fy - fz);
  const double M = std::sqrt(L * L + a * a + b * b);
  return {M, M > 0 ? std::acos(L / M) : 0.0, std::atan2(b, a)};
}

Vec3 mshToRgb(const Vec3& msh) {
  const double L = msh.x() * std::cos(msh.y());
  const double a = msh.x() * std::sin(msh.y()) * std::cos(msh.z());
  const double b = msh.x() * std::sin(msh.y()) * std::sin(msh.z());
  const double fy = (L + 16) / 116, fx = fy + a / 500, fz = fy - b / 200;
  const Vec3 xyz(kWhite.x() * labFinv(fx), kWhite.y() * labFinv(fy), kWhite.z() * labFinv(fz));
  const Vec3 l(3.2406 * xyz.x() - 1.5372 * xyz.y() - 0.4986 * xyz.z(),
               -0.9689 * xyz.x() + 1.8758 * xyz.y() + 0.0415 * xyz.z(),
               0.0557 * xyz.x() - 0.2040 * xyz.y() + 1.0570 * xyz.z());
  return {toSrgb(std::clamp(l.x(), 0.0, 1.0)), toSrgb(std::clamp(l.y(), 0.0, 1.0)),
          toSrgb(std::clamp(l.z(), 0.0, 1.0))};
}

// Moreland Sec. 4: the hue of an unsaturated end is spun so the ramp does not swing through hues.
double adjustHue(const Vec3& msh, double mUnsat) {
  if (msh.x() >= mUnsat) return msh.z();
  const double spin =
      msh.y() * std::sqrt(mUnsat * mUnsat - msh.x() * msh.x()) / (msh.x() * std::sin(msh.y()));
  return msh.z() > -kPi / 3 ? msh.z() + spin : msh.z() - spin;
}

Vec3 divergingInterp(double x, const Vec3& rgb1, const Vec3& rgb2) {
  Vec3 a = rgbToMsh(rgb1), b = rgbToMsh(rgb2);
  // Two saturated, distinct hues: pass through an unsaturated white of magnitude max(M1, M2, 88).
  if (a.y() > 0.05 && b.y() > 0.05 && std::abs(a.z() - b.z()) > kPi / 3) {
    const double mMid = std::max({a.x(), b.x(), 88.0});
    if (x < 0.5) {
      b = Vec3(mMid, 0, 0);
      x = 2 * x;
    } else {
      a = Vec3(mMid, 0, 0);
      x = 2 * x - 1;
    }
  }
  if (a.y() < 0.05 && b.y() > 0.05)
    a.z() = adjustHue(b, a.x());
  else if (b.y() < 0.05 && a.y() > 0.05)
    b.z() = adjustHue(a, b.x());
  return mshToRgb((1 - x) * a + x * b);
}

std::array<Rgb8, 256> coolWarm() {
  // Moreland's endpoints: (59, 76, 192) blue and (180, 4, 38) red.
  const Vec3 cool(59 / 255.0, 76 / 255.0, 192 / 255.0), warm(180 / 255.0, 4 / 255.0, 38 / 255.0);
  std::array<Rgb8, 256> t{};
  for (int i = 0; i < 256; ++i) {
    const Vec3 c = divergingInterp(i / 255.0, cool, warm);
    for (int k = 0; k < 3; ++k) t[i][k] = static_cast<uint8_t>(std::lround(255 * c[k]));
  }
  return t;
}

}  // namespace

Colormap parseColormap(const std::string& name) {
  if (name == "viridis") return Colormap::kViridis;
  if (name == "magma") return Colormap::kMagma;
  if (name == "turbo") return Colormap::kTurbo;
  if (name == "coolwarm") return Colormap::kCoolWarm;
  throw td::engine::UsageError("unknown colormap '" + name +
                               "' (expected viridis, magma, turbo or coolwarm)");
}

const char* colormapName(Colormap map) {
  switch (map) {
    case Colormap::kViridis:
      return "viridis";
    case Colormap::kMagma:
      return "magma";
    case Colormap::kTurbo:
      return "turbo";
    case Colormap::kCoolWarm:
      return "coolwarm";
  }
  return "?";
}

const std::array<Rgb8, 256>& colormapTable(Colormap map) {
  static const std::array<Rgb8, 256> viridis = fromOpenCv(cv::COLORMAP_VIRIDIS);
  static const std::array<Rgb8, 256> magma = fromOpenCv(cv::COLORMAP_MAGMA);
  static const std::array<Rgb8, 256> turbo = fromOpenCv(cv::COLORMAP_TURBO);
  static const std::array<Rgb8, 256> coolwarm = coolWarm();
  switch (map) {
    case Colormap::kViridis:
      return viridis;
    case Colormap::kMagma:
      return magma;
    case Colormap::kTurbo:
      return turbo;
    case Colormap::kCoolWarm:
      return coolwarm;
  }
  return viridis;
}

Rgb8 colormapRgb(Colormap map, double t) {
  if (std::isnan(t)) return {128, 128, 128};
  const auto& table = colormapTable(map);
  const double x = std::clamp(t, 0.0, 1.0) * 255.0;
  const int i = std::min(254, static_cast<int>(x));
  const double f = x - i;
  Rgb8 out;
  for (int k = 0; k < 3; ++k) {
    out[k] = static_cast<uint8_t>(std::lround((1 - f) * table[i][k] + f * table[i + 1][k]));
  }
  return out;
}

}  // namespace td::render
