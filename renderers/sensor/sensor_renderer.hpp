// The synthetic world's camera: draws a WorldSnapshot through a pinhole CameraModel with OpenGL on
// an OSMesa context, returning RGB and metric depth (td::engine::world::CameraRenderer).
#pragma once
#include <cstdint>
#include <memory>

#include "engine/world/snapshot.hpp"

namespace td::render {

// Conventions (what the tests pin down):
//  - Projection is exactly K: a camera-frame point (x, y, z), z > 0, lands at OpenCV pixel
//    u = fx x/z + s y/z + cx, v = fy y/z + cy, where integer (u, v) is a pixel centre (OpenCV);
//    in GL window coordinates that centre is (u + 0.5, v + 0.5).
//  - depth[i] is the camera-frame z of the surface seen at pixel i (metres), +inf for sky.
//  - Images are row-major, top row first (v = 0 first), rgb 3 bytes per pixel.
//  - Ground polygons and painted lines draw in ascending `layer` (polygons before lines on a tie,
//    then input order); lines sit 1 cm above the road. Boxes, cylinders and spheres are lit by one
//    directional sun, plus mild distance fog towards the horizon colour.
//  - Static geometry (ground polygons, lines) is uploaded once and reused while its content hash
//    stays the same; instances are re-uploaded per call into the same buffers.
// One renderer owns one OSMesa context; render() is serialised by a mutex and restores the GL
// loader's previous source on return, so it may be called inside a GLFW application.
std::unique_ptr<td::engine::world::CameraRenderer> makeOsmesaCameraRenderer();

// How many times `renderer` (from makeOsmesaCameraRenderer) triangulated and uploaded the static
// ground geometry; 0 for any other CameraRenderer. For tests and benchmarks of the cache.
uint64_t sensorStaticUploads(const td::engine::world::CameraRenderer& renderer);

}  // namespace td::render
