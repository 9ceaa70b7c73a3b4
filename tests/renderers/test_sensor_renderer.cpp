// Sensor renderer tests (OSMesa): exact pinhole projection, metric depth, clipping behind the
// camera, the horizon row, layer order, the static-geometry cache and a golden image.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.hpp"
#include "renderers/sensor/sensor_renderer.hpp"
#include "tests/renderers/sensor_test_scenes.hpp"

namespace td::render {
namespace {

using namespace td::engine::world;
using td::engine::Pose2;
using test::levelCamera;

// One renderer for the whole file: creating OSMesa contexts and shaders costs ~50 ms each.
CameraRenderer& renderer() {
  static auto r = makeOsmesaCameraRenderer();
  return *r;
}

float depthAt(const CameraImage& img, int col, int row) {
  return img.depth[row * img.width + col];
}
std::array<int, 3> rgbAt(const CameraImage& img, int col, int row) {
  const size_t i = (static_cast<size_t>(row) * img.width + col) * 3;
  return {img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]};
}

WorldSnapshot emptyWorld() {
  return WorldSnapshot{};
}

Box redBox(double x, double y, double z0, double l, double w, double h, double heading = 0.0) {
  Box b;
  b.pose = {x, y, heading};
  b.length = l, b.width = w, b.height = h, b.z0 = z0;
  b.color = {220, 20, 20};
  return b;
}

bool isRed(const CameraImage& img, int col, int row) {
  const auto p = rgbAt(img, col, row);
  return p[0] > 90 && p[1] < 40 && p[2] < 40;
}

// Camera 1.6 m up at ego x = 1.5, level; fx = fy = 100, cx = 80.3, cy = 40.7 (off-integer on
// purpose).
CameraModel testCamera() {
  return levelCamera(160, 96, 100, 100, 80.3, 40.7);
}

// Box: centre (21.5, 2) in ego, 0.4 m deep, 2 m wide (ego y 1..3), z 0.6..1.6.
// Its front face is at ego x = 21.3, so camera z = 21.3 - 1.5 = 19.8; camera x = -ego y in
// [-3, -1] -> u = 100 x / 19.8 + 80.3 in [65.15, 75.25]: columns 66..75 have centres inside.
// Camera y = 1.6 - ego z in [0, 1.0] -> v = 100 y / 19.8 + 40.7 in [40.7, 45.75]: rows 41..45.
void expectHandBox(const CameraImage& img) {
  const int row = 43;
  for (int c = 66; c <= 75; ++c) EXPECT_TRUE(isRed(img, c, row)) << "col " << c;
  for (int c : {63, 64, 77, 78}) EXPECT_FALSE(isRed(img, c, row)) << "col " << c;
  for (int r = 41; r <= 45; ++r) EXPECT_TRUE(isRed(img, 70, r)) << "row " << r;
  for (int r : {38, 39, 47, 48}) EXPECT_FALSE(isRed(img, 70, r)) << "row " << r;
  EXPECT_NEAR(depthAt(img, 70, row), 19.8, 19.8 * 0.002);
}

TEST(SensorRenderer, BoxLandsOnThePixelsKPredicts) {
  WorldSnapshot w = emptyWorld();
  w.boxes.push_back(redBox(21.5, 2.0, 0.6, 0.4, 2.0, 1.0));
  const CameraImage img = renderer().render(w, Pose2(0, 0, 0), testCamera());
  ASSERT_EQ(img.width, 160);
  ASSERT_EQ(img.height, 96);
  ASSERT_EQ(img.rgb.size(), 160u * 96u * 3u);
  ASSERT_EQ(img.depth.size(), 160u * 96u);
  expectHandBox(img);
}

TEST(SensorRenderer, EgoPoseMovesTheWorldNotTheImage) {
  // The same ego-frame box seen from an ego far from the origin and turned: identical coverage.
  const Pose2 ego(1234.5, -987.25, 0.7);
  const Eigen::Vector2d centre = ego.apply({21.5, 2.0});
  WorldSnapshot w = emptyWorld();
  w.boxes.push_back(redBox(centre.x(), centre.y(), 0.6, 0.4, 2.0, 1.0, 0.7));
  expectHandBox(renderer().render(w, ego, testCamera()));
}

TEST(SensorRenderer, RotatedCameraProjectsThroughK) {
  // A yawed (35 deg left) and pitched (8 deg down) camera, with skew-free K and a non-square
  // pixel. Expected pixel from u = K R^T (p - t) computed here in double.
  CameraModel cam =
      levelCamera(200, 120, 150, 140, 97.2, 61.9, 1.7, 35 * M_PI / 180, 8 * M_PI / 180);
  const Eigen::Matrix3d R = cam.camToEgo.block<3, 3>(0, 0);
  const Eigen::Vector3d t = cam.camToEgo.block<3, 1>(0, 3);
  // A small cube whose near face centre is our target: place it along the ray through a pixel.
  const Eigen::Vector3d target(14.0, 9.0, 0.9);  // ego frame
  const Eigen::Vector3d pc = R.transpose() * (target - t);
  ASSERT_GT(pc.z(), 1.0);
  const Eigen::Vector3d uvw = cam.K * pc;
  const double u = uvw.x() / uvw.z(), v = uvw.y() / uvw.z();
  WorldSnapshot w = emptyWorld();
  w.boxes.push_back(redBox(target.x(), target.y(), target.z() - 0.15, 0.3, 0.3, 0.3));
  const CameraImage img = renderer().render(w, Pose2(0, 0, 0), cam);
  const int cu = static_cast<int>(std::lround(u)), cv = static_cast<int>(std::lround(v));
  ASSERT_TRUE(cu > 3 && cu < 196 && cv > 3 && cv < 116) << u << " " << v;
  EXPECT_TRUE(isRed(img, cu, cv)) << "u=" << u << " v=" << v;
  // The cube spans about 0.3 * 150 / z pixels; 4 px away from the centre is outside it.
  const double halfPx = 0.5 * 0.3 * 150 / pc.z() + 1.5;
  for (int d : {-1, 1}) {
    EXPECT_FALSE(isRed(img, cu + d * static_cast<int>(std::ceil(halfPx + 1)), cv));
    EXPECT_FALSE(isRed(img, cu, cv + d * static_cast<int>(std::ceil(halfPx + 1))));
  }
  // Depth is camera z, which for the cube centre is pc.z() minus up to half the cube size.
  EXPECT_NEAR(depthAt(img, cu, cv), pc.z(), 0.2);
}

TEST(SensorRenderer, GroundDepthMatchesTheRayPlaneDistance) {
  const CameraImage img = renderer().render(emptyWorld(), Pose2(0, 0, 0), testCamera());
  // Level camera 1.6 m up: the ray through row v hits the ground at camera z = 1.6 fy / (v - cy).
  for (int row : {45, 60, 95}) {
    const double expected = 1.6 * 100.0 / (row - 40.7);
    for (int col : {0, 80, 159}) {
      EXPECT_NEAR(depthAt(img, col, row), expected, expected * 0.02) << row << "," << col;
    }
  }
}

TEST(SensorRenderer, SkyGroundSplitAtTheHorizonRow) {
  WorldSnapshot w = emptyWorld();
  const CameraImage img = renderer().render(w, Pose2(0, 0, 0), testCamera());
  // cy = 40.7: row 40's centre ray points up (sky), row 41's points down (ground).
  for (int col = 0; col < img.width; ++col) {
    for (int row = 0; row <= 40; ++row) ASSERT_TRUE(std::isinf(depthAt(img, col, row))) << row;
    for (int row = 41; row < img.height; ++row) ASSERT_TRUE(std::isfinite(depthAt(img, col, row)));
  }
  // Top row is sky-coloured (bluish), bottom row ground-coloured (greenish).
  const auto top = rgbAt(img, 80, 0), bottom = rgbAt(img, 80, 95);
  EXPECT_GT(top[2], top[1]);
  EXPECT_GT(bottom[1], bottom[2]);
  EXPECT_NEAR(top[2], w.skyTop.b, 45);
}

TEST(SensorRenderer, BoxBehindTheCameraIsNotDrawn) {
  const CameraImage empty = renderer().render(emptyWorld(), Pose2(0, 0, 0), testCamera());
  WorldSnapshot w = emptyWorld();
  w.boxes.push_back(redBox(-10.0, 0.0, 0.0, 4.0, 4.0, 4.0));  // behind
  w.boxes.push_back(redBox(1.0, 0.0, 0.5, 0.5, 0.5, 0.5));    // just behind the lens (x < 1.5)
  const CameraImage behind = renderer().render(w, Pose2(0, 0, 0), testCamera());
  EXPECT_EQ(behind.rgb, empty.rgb);
  for (size_t i = 0; i < empty.depth.size(); ++i) {
    ASSERT_TRUE(behind.depth[i] == empty.depth[i] ||
                (std::isinf(behind.depth[i]) && std::isinf(empty.depth[i])));
  }
}

TEST(SensorRenderer, WallThroughTheCameraPlaneIsClippedNotMirrored) {
  // A wall on the left from 20 m behind to 30 m ahead: only its front part is visible (left side of
  // the image) and every depth stays positive.
  WorldSnapshot w = emptyWorld();
  w.boxes.push_back(redBox(5.0, 4.0, 0.0, 50.0, 0.3, 3.0));
  const CameraImage img = renderer().render(w, Pose2(0, 0, 0), testCamera());
  int redLeft = 0, redRight = 0;
  for (int r = 0; r < img.height; ++r) {
    for (int c = 0; c < img.width; ++c) {
      const float d = depthAt(img, c, r);
      ASSERT_TRUE(d > 0.0f) << c << "," << r;
      if (isRed(img, c, r)) (c < 80 ? redLeft : redRight)++;
    }
  }
  EXPECT_GT(redLeft, 200);
  EXPECT_EQ(redRight, 0);
}

TEST(SensorRenderer, HigherLayerPaintsOverLower) {
  WorldSnapshot w = emptyWorld();
  // Listed top layer first, so the input order alone would paint it underneath.
  w.ground.push_back({{{8, -2}, {12, -2}, {12, 2}, {8, 2}}, {230, 30, 30}, 2});
  w.ground.push_back({{{6, -4}, {14, -4}, {14, 4}, {6, 4}}, {30, 30, 230}, 1});
  // Pixel of ego point (10, 0, 0): camera z = 8.5, y = 1.6 -> v = 40.7 + 160/8.5 = 59.5, u = 80.3.
  const CameraImage img = renderer().render(w, Pose2(0, 0, 0), testCamera());
  const auto centre = rgbAt(img, 80, 59);
  EXPECT_GT(centre[0], 2 * centre[2]);
  EXPECT_NEAR(depthAt(img, 80, 59), 1.6 * 100 / (59 - 40.7), 0.1);
  // Ego point (13, 0): blue ring. v = 40.7 + 160 / 11.5 = 54.6.
  const auto ring = rgbAt(img, 80, 55);
  EXPECT_GT(ring[2], 2 * ring[0]);
}

TEST(SensorRenderer, StaticGeometryUploadsOnlyWhenItChanges) {
  auto r = makeOsmesaCameraRenderer();
  WorldSnapshot w = test::busyStreet(7);
  const CameraModel cam = testCamera();
  r->render(w, Pose2(0, 0, 0), cam);
  r->render(w, Pose2(1, 0, 0.1), cam);
  w.boxes[0].pose.x += 3.0;  // dynamic change only
  r->render(w, Pose2(2, 0, 0), cam);
  EXPECT_EQ(sensorStaticUploads(*r), 1u);
  w.lines[0].color.r = 1;  // static change
  r->render(w, Pose2(2, 0, 0), cam);
  EXPECT_EQ(sensorStaticUploads(*r), 2u);
}

TEST(SensorRenderer, BadCameraIsAClearError) {
  CameraModel cam = testCamera();
  cam.name = "CAM_BAD";
  cam.K(0, 0) = 0;
  try {
    renderer().render(emptyWorld(), Pose2(0, 0, 0), cam);
    FAIL() << "expected an error";
  } catch (const td::engine::Error& e) {
    EXPECT_NE(std::string(e.what()).find("CAM_BAD"), std::string::npos) << e.what();
  }
  cam = testCamera();
  cam.width = 0;
  EXPECT_THROW(renderer().render(emptyWorld(), Pose2(0, 0, 0), cam), td::engine::Error);
}

}  // namespace
}  // namespace td::render
