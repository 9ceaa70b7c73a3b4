// Ear-clipping triangulation, painted-line quads and unit meshes: areas and orientations by hand.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "renderers/sensor/ground_mesh.hpp"

namespace td::render::sensor {
namespace {

using Vec2 = Eigen::Vector2d;

double signedArea(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

double coveredArea(const std::vector<Vec2>& p, const std::vector<std::array<int, 3>>& tris) {
  double sum = 0;
  for (const auto& t : tris) {
    const double a = signedArea(p[t[0]], p[t[1]], p[t[2]]);
    EXPECT_GT(a, 0.0) << "triangle not counter-clockwise";
    sum += a;
  }
  return sum;
}

TEST(Triangulate, NonConvexLShape) {
  // L: 2x2 square minus the 1x1 top-right quarter -> area 3, 6 vertices -> 4 triangles.
  const std::vector<Vec2> l = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  const auto tris = triangulatePolygon(l);
  EXPECT_EQ(tris.size(), 4u);
  EXPECT_NEAR(coveredArea(l, tris), 3.0, 1e-12);
  // No triangle may cover the missing quarter: its centre (1.5, 1.5) lies in none of them.
  for (const auto& t : tris) {
    const Vec2 q(1.5, 1.5);
    const bool in = signedArea(l[t[0]], l[t[1]], q) > 0 && signedArea(l[t[1]], l[t[2]], q) > 0 &&
                    signedArea(l[t[2]], l[t[0]], q) > 0;
    EXPECT_FALSE(in);
  }
}

TEST(Triangulate, ClockwiseCombWithDuplicates) {
  // A comb (3 teeth) listed clockwise, with a repeated point and a closing copy of the first.
  // Area: base 5x1 plus teeth 1x2 at x in [0,1], [2,3], [4,5] -> 5 + 6 = 11.
  std::vector<Vec2> ccw = {{0, 0}, {5, 0}, {5, 3}, {4, 3}, {4, 1}, {3, 1},
                           {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};
  std::vector<Vec2> cw(ccw.rbegin(), ccw.rend());
  cw.insert(cw.begin() + 3, cw[3]);
  cw.push_back(cw.front());
  const auto tris = triangulatePolygon(cw);
  EXPECT_EQ(tris.size(), 10u);
  EXPECT_NEAR(coveredArea(cw, tris), 11.0, 1e-12);
}

TEST(Triangulate, DegenerateInputs) {
  EXPECT_TRUE(triangulatePolygon({}).empty());
  EXPECT_TRUE(triangulatePolygon({{0, 0}, {1, 0}}).empty());
  EXPECT_TRUE(triangulatePolygon({{0, 0}, {1, 0}, {2, 0}}).empty());  // collinear: no area
  // A collinear extra vertex on an edge of a unit square still gives area 1.
  const std::vector<Vec2> sq = {{0, 0}, {0.5, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_NEAR(coveredArea(sq, triangulatePolygon(sq)), 1.0, 1e-12);
}

double lineArea(const td::engine::world::GroundLine& l) {
  std::vector<Vec2> t;
  appendLineTriangles(l, t);
  EXPECT_EQ(t.size() % 3, 0u);
  double sum = 0;
  for (size_t i = 0; i < t.size(); i += 3) {
    const double a = signedArea(t[i], t[i + 1], t[i + 2]);
    EXPECT_GT(a, 0.0);
    sum += a;
  }
  return sum;
}

TEST(LineTriangles, SolidAndDashedAreas) {
  td::engine::world::GroundLine l;
  l.points = {{0, 0}, {10, 0}};
  l.width = 0.2;
  EXPECT_NEAR(lineArea(l), 10 * 0.2, 1e-12);
  // Dash 3, gap 6 over 10 m: dashes [0,3] and [9,10] -> 4 m painted.
  l.dashLength = 3, l.gapLength = 6;
  EXPECT_NEAR(lineArea(l), 4 * 0.2, 1e-12);
  // Round a corner: length 2 + 5; dash 3 gap 1 -> [0,3] (crosses the corner) and [4,7] -> 6 m.
  l.points = {{0, 0}, {2, 0}, {2, 5}};
  l.dashLength = 3, l.gapLength = 1;
  EXPECT_NEAR(lineArea(l), 6 * 0.2, 1e-12);
  // No gap means solid.
  l.gapLength = 0;
  EXPECT_NEAR(lineArea(l), 7 * 0.2, 1e-12);
}

// A closed mesh's outward, counter-clockwise triangles have a positive signed volume.
double meshVolume(const UnitMesh& m) {
  double v = 0;
  auto P = [&](uint32_t i) {
    return Eigen::Vector3d(m.vertices[i * 6], m.vertices[i * 6 + 1], m.vertices[i * 6 + 2]);
  };
  for (size_t i = 0; i < m.indices.size(); i += 3) {
    v += P(m.indices[i]).dot(P(m.indices[i + 1]).cross(P(m.indices[i + 2]))) / 6.0;
  }
  return v;
}

TEST(UnitMeshes, OutwardWindingAndVolume) {
  EXPECT_NEAR(meshVolume(makeUnitBox()), 1.0, 1e-6);
  // Regular 16-gon prism: area 0.5 * 16 * sin(2 pi / 16), height 1.
  EXPECT_NEAR(meshVolume(makeUnitCylinder(16)), 8 * std::sin(2 * M_PI / 16), 1e-5);
  const double v = meshVolume(makeUnitSphere(16, 32));
  EXPECT_GT(v, 0.9 * 4.0 / 3.0 * M_PI);
  EXPECT_LT(v, 4.0 / 3.0 * M_PI);
}

}  // namespace
}  // namespace td::render::sensor
