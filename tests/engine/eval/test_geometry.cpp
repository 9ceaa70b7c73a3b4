// Geometry used by the PDM scorer: point in polygon, segment and polygon intersection, polylines.
#include <gtest/gtest.h>

#include "engine/eval/geometry.hpp"

using namespace td::engine;
using namespace td::engine::eval;

TEST(EvalGeometry, PointInConcavePolygon) {
  // L shape: the notch (1.5, 1.5) is outside although inside the bounding box.
  const Polygon l{Vec2(0, 0), Vec2(2, 0), Vec2(2, 1), Vec2(1, 1), Vec2(1, 2), Vec2(0, 2)};
  EXPECT_TRUE(pointInPolygon(l, Vec2(0.5, 0.5)));
  EXPECT_TRUE(pointInPolygon(l, Vec2(0.5, 1.5)));
  EXPECT_TRUE(pointInPolygon(l, Vec2(1.5, 0.5)));
  EXPECT_FALSE(pointInPolygon(l, Vec2(1.5, 1.5)));
  EXPECT_FALSE(pointInPolygon(l, Vec2(-0.1, 0.5)));
  EXPECT_DOUBLE_EQ(signedArea(l), 3.0);
}

TEST(EvalGeometry, SegmentIntersection) {
  EXPECT_TRUE(segmentsIntersect(Vec2(0, 0), Vec2(2, 2), Vec2(0, 2), Vec2(2, 0)));  // crossing
  EXPECT_TRUE(segmentsIntersect(Vec2(0, 0), Vec2(2, 0), Vec2(1, 0), Vec2(1, 5)));  // T touch
  EXPECT_TRUE(
      segmentsIntersect(Vec2(0, 0), Vec2(2, 0), Vec2(1, 0), Vec2(3, 0)));  // collinear overlap
  EXPECT_FALSE(
      segmentsIntersect(Vec2(0, 0), Vec2(2, 0), Vec2(3, 0), Vec2(4, 0)));  // collinear apart
  EXPECT_FALSE(segmentsIntersect(Vec2(0, 0), Vec2(2, 0), Vec2(0, 1), Vec2(2, 1)));  // parallel
  EXPECT_FALSE(
      segmentsIntersect(Vec2(0, 0), Vec2(1, 1), Vec2(2, 0), Vec2(3, -5)));  // lines cross outside
}

TEST(EvalGeometry, PolygonIntersection) {
  const Polygon big = boxCorners(0, 0, 0.0, 10, 10);
  const Polygon small = boxCorners(1, 1, 0.3, 1, 1);
  EXPECT_TRUE(polygonsIntersect(big, small));  // containment, no edge crossing
  EXPECT_TRUE(polygonsIntersect(small, big));
  EXPECT_FALSE(polygonsIntersect(big, boxCorners(20, 0, 0.0, 4, 2)));
  // Rotated 45 degrees, corner poking into a box: centres 2.9 apart, half-diagonal sqrt(2) + 1.5.
  EXPECT_TRUE(polygonsIntersect(boxCorners(0, 0, 0.0, 3, 3), boxCorners(2.9, 0, kPi / 4, 2, 2)));
  EXPECT_FALSE(polygonsIntersect(boxCorners(0, 0, 0.0, 3, 3), boxCorners(3.0, 0, kPi / 4, 2, 2)));
}

TEST(EvalGeometry, BoxCornerOrderIsFrontLeftRearLeftRearRightFrontRight) {
  const Polygon c = boxCorners(10, 5, kPi / 2, 4, 2);  // heading +y: front is +y, left is -x
  EXPECT_NEAR(c[0].x(), 9, 1e-12);
  EXPECT_NEAR(c[0].y(), 7, 1e-12);
  EXPECT_NEAR(c[1].x(), 9, 1e-12);
  EXPECT_NEAR(c[1].y(), 3, 1e-12);
  EXPECT_NEAR(c[2].x(), 11, 1e-12);
  EXPECT_NEAR(c[2].y(), 3, 1e-12);
  EXPECT_NEAR(c[3].x(), 11, 1e-12);
  EXPECT_NEAR(c[3].y(), 7, 1e-12);
}

TEST(EvalGeometry, PolylineProjectInterpolateOffset) {
  const Polyline p({Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)});
  EXPECT_DOUBLE_EQ(p.length(), 20.0);
  EXPECT_DOUBLE_EQ(p.project(Vec2(4, 3)), 4.0);
  EXPECT_DOUBLE_EQ(p.project(Vec2(12, 7)), 17.0);
  EXPECT_DOUBLE_EQ(p.project(Vec2(-5, 1)), 0.0);
  const Pose2 q = p.interpolate(15.0);
  EXPECT_DOUBLE_EQ(q.x, 10.0);
  EXPECT_DOUBLE_EQ(q.y, 5.0);
  EXPECT_NEAR(q.heading, kPi / 2, 1e-12);
  const Polyline left = p.offset(1.0);  // left of +x is +y; the corner mitres to (9, 1)
  EXPECT_NEAR(left.points()[0].y(), 1.0, 1e-12);
  EXPECT_NEAR(left.points()[1].x(), 9.0, 1e-12);
  EXPECT_NEAR(left.points()[1].y(), 1.0, 1e-12);
  EXPECT_NEAR(left.points()[2].x(), 9.0, 1e-12);
  const Polyline mid = p.sub(5.0, 12.0);
  EXPECT_NEAR(mid.length(), 7.0, 1e-12);
}
