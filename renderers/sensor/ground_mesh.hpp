// CPU geometry for the sensor renderer: polygon triangulation (ear clipping), painted-line quads
// and the unit meshes (box, cylinder, sphere) drawn instanced. No GL here, so it is tested
// directly.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "engine/world/snapshot.hpp"

namespace td::render::sensor {

// Triangulates a simple (possibly non-convex) polygon by ear clipping (Eberly, "Triangulation by
// Ear Clipping", 2002). Either orientation is accepted; repeated consecutive points and a closing
// copy of the first point are ignored. Returned triangles index `points` and are counter-clockwise.
// A self-intersecting input still yields n-2 triangles (no throw), just not a meaningful cover.
std::vector<std::array<int, 3>> triangulatePolygon(const std::vector<Eigen::Vector2d>& points);

// Appends the triangles (3 points each, counter-clockwise) of a painted line of the given width
// along `points`: one quad per segment, or per dash piece when dashLength > 0 (the dash pattern
// runs continuously over the polyline's arc length, starting with a dash).
void appendLineTriangles(const td::engine::world::GroundLine& line,
                         std::vector<Eigen::Vector2d>& triangles);

// A mesh with flat or smooth normals, counter-clockwise seen from outside.
struct UnitMesh {
  std::vector<float> vertices;  // x y z nx ny nz per vertex
  std::vector<uint32_t> indices;
};

// Box footprint [-0.5, 0.5]^2, z in [0, 1]; 24 vertices with face normals.
UnitMesh makeUnitBox();
// Radius 1, z in [0, 1], `segments` around, with caps.
UnitMesh makeUnitCylinder(int segments);
// Radius 1 centred at the origin.
UnitMesh makeUnitSphere(int stacks, int slices);

}  // namespace td::render::sensor
