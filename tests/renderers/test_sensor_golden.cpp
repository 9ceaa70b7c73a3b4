// Golden-image test of the sensor renderer on a small fixed street scene.
// Regenerate on purpose with TD_UPDATE_GOLDENS=1 (then review and commit the PNGs); on a mismatch
// the actual image and a diff image are written next to the golden as *.actual.png / *.diff.png.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "renderers/color/png_io.hpp"
#include "renderers/sensor/sensor_renderer.hpp"
#include "tests/renderers/sensor_test_scenes.hpp"

namespace td::render {
namespace {

using namespace td::engine::world;

// A T-junction: asphalt (non-convex T polygon), sidewalks, grass, dashed centre and solid edge
// lines, a zebra crossing, three cars, a building, a pole, a tree and a pedestrian.
WorldSnapshot goldenScene() {
  WorldSnapshot w;
  w.ground.push_back({{{-50, -30}, {50, -30}, {50, 30}, {-50, 30}}, {85, 125, 60}, 0});
  w.ground.push_back({{{-20, -9}, {60, -9}, {60, 9}, {-20, 9}}, {150, 150, 145}, 1});
  w.ground.push_back(
      {{{-20, -7}, {60, -7}, {60, 7}, {34, 7}, {34, 40}, {26, 40}, {26, 7}, {-20, 7}},
       {70, 70, 76},
       2});
  w.lines.push_back({{{-20, 0}, {26, 0}}, 0.15, {240, 240, 240}, 3.0, 5.0, 10});
  w.lines.push_back({{{-20, 6.8}, {26, 6.8}}, 0.2, {240, 240, 240}, 0, 0, 10});
  w.lines.push_back({{{-20, -6.8}, {60, -6.8}}, 0.2, {240, 240, 240}, 0, 0, 10});
  w.lines.push_back({{{30, 7}, {30, 40}}, 0.15, {230, 200, 50}, 2.0, 2.0, 10});
  for (int i = 0; i < 7; ++i) {  // zebra stripes across the road at x = 20
    const double y = -6 + i * 2.0;
    w.lines.push_back({{{19, y}, {22, y}}, 0.6, {235, 235, 235}, 0, 0, 11});
  }
  auto car = [&](double x, double y, double h, Rgb c) {
    Box b;
    b.pose = {x, y, h};
    b.length = 4.5, b.width = 1.9, b.height = 1.5;
    b.color = c;
    b.kind = BoxKind::kVehicle;
    w.boxes.push_back(b);
  };
  car(14, -3.5, 0.0, {200, 40, 40});
  car(30, 3.5, 3.14159, {40, 80, 200});
  car(30, 16, -1.5708, {220, 220, 220});
  Box building;
  building.pose = {40, -20, 0.2};
  building.length = 14, building.width = 12, building.height = 16;
  building.color = {185, 170, 150};
  building.kind = BoxKind::kBuilding;
  w.boxes.push_back(building);
  Box ped;
  ped.pose = {20, 8.5, 0};
  ped.length = 0.4, ped.width = 0.5, ped.height = 1.75;
  ped.color = {230, 120, 40};
  ped.kind = BoxKind::kPedestrian;
  w.boxes.push_back(ped);
  w.cylinders.push_back({{12, 8.2}, 0.12, 6.0, 0.0, {110, 110, 110}, 0.3f});
  w.cylinders.push_back({{8, -12}, 0.3, 3.0, 0.0, {100, 70, 40}, 0.3f});
  w.spheres.push_back({{8, -12, 4.2}, 2.0, {50, 125, 50}, 0.2f});
  return w;
}

std::string goldenDir() {
  return std::string(TD_SOURCE_DIR) + "/tests/renderers/golden";
}

Image8 toImage(const CameraImage& c) {
  return {c.width, c.height, 3, c.rgb};
}

// Compares with a per-channel tolerance; fails when more than `maxShare` of pixels differ.
void compareWithGolden(const std::string& name, const CameraImage& actual) {
  const std::string golden = goldenDir() + "/" + name + ".png";
  const char* update = std::getenv("TD_UPDATE_GOLDENS");
  if (update != nullptr && std::string(update) == "1") {
    writePng(golden, toImage(actual));
    GTEST_SKIP() << "regenerated " << golden;
  }
  ASSERT_TRUE(std::filesystem::exists(golden))
      << golden << " is missing; run with TD_UPDATE_GOLDENS=1 to create it";
  const Image8 want = readPng(golden, 3);
  ASSERT_EQ(want.width, actual.width);
  ASSERT_EQ(want.height, actual.height);
  constexpr int kTolerance = 12;       // per channel, 8-bit: absorbs llvmpipe/CPU rounding changes
  constexpr double kMaxShare = 0.005;  // of all pixels
  Image8 diff{actual.width, actual.height, 3, std::vector<uint8_t>(actual.rgb.size(), 0)};
  size_t differing = 0;
  for (size_t p = 0; p < actual.rgb.size() / 3; ++p) {
    int worst = 0;
    for (int k = 0; k < 3; ++k) {
      worst = std::max(worst, std::abs(int(actual.rgb[3 * p + k]) - int(want.pixels[3 * p + k])));
    }
    if (worst > kTolerance) {
      ++differing;
      diff.pixels[3 * p] = 255;
    } else {
      diff.pixels[3 * p + 1] = static_cast<uint8_t>(std::min(255, worst * 20));
    }
  }
  const double share = double(differing) / double(actual.rgb.size() / 3);
  if (share > kMaxShare) {
    writePng(goldenDir() + "/" + name + ".actual.png", toImage(actual));
    writePng(goldenDir() + "/" + name + ".diff.png", diff);
  }
  EXPECT_LE(share, kMaxShare) << differing << " pixels differ by more than " << kTolerance
                              << "; wrote " << name << ".actual.png and " << name << ".diff.png in "
                              << goldenDir();
}

TEST(SensorGolden, FrontAndLeftCamera) {
  auto r = makeOsmesaCameraRenderer();
  const WorldSnapshot w = goldenScene();
  const td::engine::Pose2 ego(0, -3.5, 0.05);
  compareWithGolden(
      "sensor_front",
      r->render(w, ego, test::levelCamera(256, 128, 140, 140, 128, 62, 1.6, 0, 0.03)));
  compareWithGolden(
      "sensor_left",
      r->render(w, ego, test::levelCamera(256, 128, 140, 140, 128, 62, 1.6, 0.9, 0.03)));
}

}  // namespace
}  // namespace td::render
