// Ear-clipping triangulation, painted-line quads and unit meshes for the sensor renderer.
#include "renderers/sensor/ground_mesh.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/se2.hpp"

namespace td::render::sensor {
namespace {

using Vec2 = Eigen::Vector2d;

double cross(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Inside or on the border of the counter-clockwise triangle abc.
bool inTriangle(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  constexpr double kEps = 1e-12;
  return cross(a, b, p) >= -kEps && cross(b, c, p) >= -kEps && cross(c, a, p) >= -kEps;
}

}  // namespace

std::vector<std::array<int, 3>> triangulatePolygon(const std::vector<Vec2>& points) {
  std::vector<int> v;
  v.reserve(points.size());
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    if (!points[i].allFinite()) continue;
    if (!v.empty() && (points[i] - points[v.back()]).norm() < 1e-9) continue;
    v.push_back(i);
  }
  while (v.size() > 1 && (points[v.front()] - points[v.back()]).norm() < 1e-9) v.pop_back();
  std::vector<std::array<int, 3>> out;
  if (v.size() < 3) return out;

  double area2 = 0.0;  // shoelace
  for (size_t i = 0; i < v.size(); ++i) {
    const Vec2& a = points[v[i]];
    const Vec2& b = points[v[(i + 1) % v.size()]];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  if (area2 < 0.0) std::reverse(v.begin(), v.end());
  out.reserve(v.size() - 2);

  // Clip one ear per pass. An ear is a convex corner whose triangle holds no other vertex.
  size_t guard = 0;
  while (v.size() > 3 && guard++ < points.size() * points.size() + 16) {
    const size_t n = v.size();
    bool clipped = false;
    for (size_t i = 0; i < n && !clipped; ++i) {
      const int ip = v[(i + n - 1) % n], ic = v[i], in = v[(i + 1) % n];
      const Vec2 &a = points[ip], &b = points[ic], &c = points[in];
      const double turn = cross(a, b, c);
      if (turn <= 0.0) continue;  // reflex or collinear corner: not an ear
      bool empty = true;
      for (size_t k = 0; k < n && empty; ++k) {
        const int j = v[k];
        if (j == ip || j == ic || j == in) continue;
        const Vec2& p = points[j];
        if ((p - a).norm() < 1e-12 || (p - b).norm() < 1e-12 || (p - c).norm() < 1e-12) continue;
        if (inTriangle(p, a, b, c)) empty = false;
      }
      if (!empty) continue;
      out.push_back({ip, ic, in});
      v.erase(v.begin() + static_cast<long>(i));
      clipped = true;
    }
    if (!clipped) {
      // No ear: the rest is degenerate (collinear runs) or self-intersecting. Drop a collinear
      // vertex if there is one (it adds no area), else clip the first corner so the loop ends.
      bool dropped = false;
      for (size_t i = 0; i < n && !dropped; ++i) {
        const double turn = cross(points[v[(i + n - 1) % n]], points[v[i]], points[v[(i + 1) % n]]);
        if (std::abs(turn) < 1e-12) {
          v.erase(v.begin() + static_cast<long>(i));
          dropped = true;
        }
      }
      if (!dropped) {
        out.push_back({v[n - 1], v[0], v[1]});
        v.erase(v.begin());
      }
    }
  }
  if (v.size() == 3 && std::abs(cross(points[v[0]], points[v[1]], points[v[2]])) > 0.0) {
    out.push_back({v[0], v[1], v[2]});
  }
  return out;
}

void appendLineTriangles(const td::engine::world::GroundLine& line, std::vector<Vec2>& tris) {
  if (line.points.size() < 2 || !(line.width > 0.0)) return;
  const double half = 0.5 * line.width;
  const bool dashed = line.dashLength > 0.0 && line.gapLength > 0.0;
  const double period = line.dashLength + line.gapLength;
  auto quad = [&](const Vec2& p0, const Vec2& p1, const Vec2& nrm) {
    const Vec2 a = p0 - nrm * half, b = p1 - nrm * half, c = p1 + nrm * half, d = p0 + nrm * half;
    tris.insert(tris.end(), {a, b, c, a, c, d});  // normal is the left of the direction: CCW
  };
  double s = 0.0;  // arc length at the segment start
  for (size_t i = 0; i + 1 < line.points.size(); ++i) {
    const Vec2 &p0 = line.points[i], &p1 = line.points[i + 1];
    const Vec2 d = p1 - p0;
    const double len = d.norm();
    if (!(len > 1e-9)) continue;
    const Vec2 dir = d / len, nrm(-dir.y(), dir.x());
    if (!dashed) {
      quad(p0, p1, nrm);
    } else {
      // Pieces of [s, s+len] that fall inside a dash [k*period, k*period + dashLength].
      double t = 0.0;
      while (t < len) {
        const double phase = std::fmod(s + t, period);
        if (phase < line.dashLength) {
          const double t1 = std::min(len, t + std::max(line.dashLength - phase, 1e-9));
          quad(p0 + dir * t, p0 + dir * t1, nrm);
          t = t1;
        } else {
          t += std::max(period - phase, 1e-9);  // never stall on rounding
        }
      }
    }
    s += len;
  }
}

UnitMesh makeUnitBox() {
  UnitMesh m;
  // Each face: normal n and in-plane axes u, v with u x v = n, so (-,-) (+,-) (+,+) (-,+) is CCW.
  const std::array<std::array<Eigen::Vector3d, 3>, 6> faces = {{
      {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, 1)},
      {Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 1, 0)},
      {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0)},
      {Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1)},
      {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)},
      {Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0, 0)},
  }};
  for (const auto& f : faces) {
    const Eigen::Vector3d c = 0.5 * f[0] + Eigen::Vector3d(0, 0, 0.5);
    const uint32_t base = static_cast<uint32_t>(m.vertices.size() / 6);
    const double su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = c + 0.5 * su[k] * f[1] + 0.5 * sv[k] * f[2];
      m.vertices.insert(m.vertices.end(), {float(p.x()), float(p.y()), float(p.z()),
                                           float(f[0].x()), float(f[0].y()), float(f[0].z())});
    }
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  return m;
}

UnitMesh makeUnitCylinder(int segments) {
  UnitMesh m;
  auto push = [&](double x, double y, double z, double nx, double ny, double nz) {
    m.vertices.insert(m.vertices.end(),
                      {float(x), float(y), float(z), float(nx), float(ny), float(nz)});
    return static_cast<uint32_t>(m.vertices.size() / 6 - 1);
  };
  for (int i = 0; i < segments; ++i) {
    const double a0 = 2.0 * td::engine::kPi * i / segments;
    const double a1 = 2.0 * td::engine::kPi * (i + 1) / segments;
    const double c0 = std::cos(a0), s0 = std::sin(a0), c1 = std::cos(a1), s1 = std::sin(a1);
    // Side: seen from outside, increasing angle runs to the right, so b0 b1 t1 t0 is CCW.
    const uint32_t b0 = push(c0, s0, 0, c0, s0, 0), b1 = push(c1, s1, 0, c1, s1, 0);
    const uint32_t t1 = push(c1, s1, 1, c1, s1, 0), t0 = push(c0, s0, 1, c0, s0, 0);
    m.indices.insert(m.indices.end(), {b0, b1, t1, b0, t1, t0});
    const uint32_t tc = push(0, 0, 1, 0, 0, 1), u0 = push(c0, s0, 1, 0, 0, 1),
                   u1 = push(c1, s1, 1, 0, 0, 1);
    m.indices.insert(m.indices.end(), {tc, u0, u1});
    const uint32_t bc = push(0, 0, 0, 0, 0, -1), d0 = push(c0, s0, 0, 0, 0, -1),
                   d1 = push(c1, s1, 0, 0, 0, -1);
    m.indices.insert(m.indices.end(), {bc, d1, d0});
  }
  return m;
}

UnitMesh makeUnitSphere(int stacks, int slices) {
  UnitMesh m;
  for (int i = 0; i <= stacks; ++i) {
    const double th = td::engine::kPi * i / stacks;  // 0 at the top
    for (int j = 0; j <= slices; ++j) {
      const double ph = 2.0 * td::engine::kPi * j / slices;
      const double x = std::sin(th) * std::cos(ph), y = std::sin(th) * std::sin(ph),
                   z = std::cos(th);
      m.vertices.insert(m.vertices.end(),
                        {float(x), float(y), float(z), float(x), float(y), float(z)});
    }
  }
  const uint32_t row = static_cast<uint32_t>(slices + 1);
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const uint32_t ul = i * row + j, ur = ul + 1, ll = ul + row, lr = ll + 1;
      // Seen from outside (up = towards the top pole), increasing longitude runs to the right.
      m.indices.insert(m.indices.end(), {ll, lr, ur, ll, ur, ul});
    }
  }
  return m;
}

}  // namespace td::render::sensor
