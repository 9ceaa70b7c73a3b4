// Colormap endpoints against the published tables, Moreland's cool-warm midpoint, PNG round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "renderers/color/colormap.hpp"
#include "renderers/color/png_io.hpp"

namespace td::render {
namespace {

void expectNear(const Rgb8& got, const Rgb8& want, int tol, const char* what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], tol) << what << " channel " << k;
}

TEST(Colormap, EndpointsMatchPublishedValues) {
  // matplotlib's _cm_listed.py first/last rows times 255: viridis (0.267004, 0.004874, 0.329415),
  // (0.993248, 0.906157, 0.143936); magma (0.001462, 0.000466, 0.013866), (0.987053, 0.991438,
  // 0.749504); Google's turbo (0.18995, 0.07176, 0.23217), (0.4796, 0.01583, 0.01055).
  expectNear(colormapRgb(Colormap::kViridis, 0.0), {68, 1, 84}, 1, "viridis(0)");
  expectNear(colormapRgb(Colormap::kViridis, 1.0), {253, 231, 37}, 1, "viridis(1)");
  expectNear(colormapRgb(Colormap::kMagma, 0.0), {0, 0, 4}, 1, "magma(0)");
  expectNear(colormapRgb(Colormap::kMagma, 1.0), {252, 253, 191}, 1, "magma(1)");
  expectNear(colormapRgb(Colormap::kTurbo, 0.0), {48, 18, 59}, 1, "turbo(0)");
  expectNear(colormapRgb(Colormap::kTurbo, 1.0), {122, 4, 3}, 1, "turbo(1)");
  // Moreland 2009: ends (59, 76, 192) and (180, 4, 38), unsaturated grey (221, 221, 221) midway.
  expectNear(colormapRgb(Colormap::kCoolWarm, 0.0), {59, 76, 192}, 1, "coolwarm(0)");
  expectNear(colormapRgb(Colormap::kCoolWarm, 1.0), {180, 4, 38}, 1, "coolwarm(1)");
  expectNear(colormapRgb(Colormap::kCoolWarm, 0.5), {221, 221, 221}, 2, "coolwarm(0.5)");
}

TEST(Colormap, ClampsInterpolatesAndNames) {
  EXPECT_EQ(colormapRgb(Colormap::kViridis, -3.0), colormapRgb(Colormap::kViridis, 0.0));
  EXPECT_EQ(colormapRgb(Colormap::kViridis, 7.0), colormapRgb(Colormap::kViridis, 1.0));
  EXPECT_EQ(colormapRgb(Colormap::kMagma, std::nan("")), (Rgb8{128, 128, 128}));
  // Halfway between entries 10 and 11 is their rounded mean.
  const auto& t = colormapTable(Colormap::kTurbo);
  const Rgb8 mid = colormapRgb(Colormap::kTurbo, 10.5 / 255.0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(mid[k], 0.5 * (t[10][k] + t[11][k]), 0.51);
  // Viridis is perceptually ordered: luminance rises monotonically over the table.
  const auto& v = colormapTable(Colormap::kViridis);
  for (int i = 8; i < 256; i += 8) {
    auto lum = [](const Rgb8& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; };
    EXPECT_GT(lum(v[i]), lum(v[i - 8])) << i;
  }
  for (const char* n : {"viridis", "magma", "turbo", "coolwarm"}) {
    EXPECT_STREQ(colormapName(parseColormap(n)), n);
  }
  EXPECT_THROW(parseColormap("jet"), td::engine::UsageError);
}

TEST(PngIo, RoundTripAndErrors) {
  const std::string dir = std::string(TD_BINARY_DIR) + "/test_png_io";
  std::filesystem::create_directories(dir);
  Image8 img{5, 3, 3, {}};
  for (int i = 0; i < 15; ++i)
    img.pixels.insert(img.pixels.end(), {uint8_t(i * 17), uint8_t(255 - i), 7});
  writePng(dir + "/a.png", img);
  const Image8 back = readPng(dir + "/a.png", 3);
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.pixels, img.pixels);  // PNG is lossless; RGB order survives OpenCV's BGR
  const Image8 rgba = readPng(dir + "/a.png", 4);
  EXPECT_EQ(rgba.pixels[4 * 14 + 0], 14 * 17);
  EXPECT_EQ(rgba.pixels[4 * 14 + 3], 255);

  Image8 bad{5, 3, 3, std::vector<uint8_t>(10)};
  EXPECT_THROW(writePng(dir + "/b.png", bad), td::engine::Error);
  try {
    readPng(dir + "/missing.png");
    FAIL();
  } catch (const td::engine::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos);
  }
  td::engine::writeFileAtomic(dir + "/junk.png", "not a png");
  EXPECT_THROW(readPng(dir + "/junk.png"), td::engine::InputError);
}

}  // namespace
}  // namespace td::render
