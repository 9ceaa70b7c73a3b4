// OpenGL implementation of the world's CameraRenderer on an OSMesa context: full-screen sky +
// infinite ground pass, layered ground polygons and painted lines, instanced lit
// boxes/cylinders/spheres, with an exact pinhole projection and a second float attachment holding
// metric camera-z depth.
#include "renderers/sensor/sensor_renderer.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include "engine/core/error.hpp"
#include "engine/core/hash.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/gl_context.hpp"
#include "renderers/gl/shader.hpp"
#include "renderers/sensor/ground_mesh.hpp"

namespace td::render {
namespace {

using namespace td::engine::world;
using td::engine::Error;

constexpr float kNear = 0.05f;          // near plane (m); reversed Z has no far plane
constexpr float kLineLift = 0.01f;      // painted lines sit this far above the road (m)
constexpr float kFogDensity = 0.0015f;  // per metre; exp(-d * density) keeps 86% at 100 m
constexpr int kMaxSize = 8192;

// Shared lighting: one sun (azimuth 135 deg, elevation 50 deg) plus a sky/ground hemisphere term,
// so faces of a box facing different ways get visibly different brightness.
const char* kLightGlsl = R"(
const vec3 kSun = vec3(-0.4545, 0.4545, 0.7660);
float lightOf(vec3 n) {
  float lambert = max(dot(n, kSun), 0.0);
  float hemi = 0.5 + 0.5 * n.z;
  return 0.30 + 0.25 * hemi + 0.55 * lambert;
}
uniform vec3 uFogColor;
uniform float uFogDensity;
vec3 fogged(vec3 c, float dist) { return mix(uFogColor, c, exp(-dist * uFogDensity)); }
)";

// Pass 1: every pixel casts its ray through K^-1; rays that go down hit the z = 0 plane (ground),
// the others see the sky gradient. Writes colour, camera-z depth and the reversed-Z depth (near/z)
// that the rasterised geometry uses, so later passes depth-test against it.
const char* kSkyVs = R"(#version 330 core
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  gl_Position = vec4(p, 0.0, 1.0);
})";
const char* kSkyFsTail = R"(
uniform mat3 uKinv;
uniform mat3 uCamToWorld;
uniform vec3 uCamPos;
uniform vec3 uGround, uSkyTop, uSkyHorizon;
uniform float uNear;
layout(location = 0) out vec4 outColor;
layout(location = 1) out float outDepth;
void main() {
  // GL window centre (i + 0.5, j + 0.5) is OpenCV pixel (i, j); rows were mapped v -> window y.
  vec3 dc = uKinv * vec3(gl_FragCoord.xy - 0.5, 1.0);
  dc /= dc.z;
  vec3 dw = uCamToWorld * dc;
  if (dw.z < 0.0 && uCamPos.z > 0.0) {
    float t = -uCamPos.z / dw.z;  // camera z of the hit, since dc.z == 1
    outColor = vec4(fogged(uGround * lightOf(vec3(0.0, 0.0, 1.0)), t * length(dw)), 1.0);
    outDepth = t;
    gl_FragDepth = clamp(uNear / t, 0.0, 1.0);
  } else {
    float e = clamp(dw.z / length(dw), 0.0, 1.0);
    outColor = vec4(mix(uSkyHorizon, uSkyTop, smoothstep(0.0, 0.6, e)), 1.0);
    outDepth = uintBitsToFloat(0x7F800000u);  // +inf
    gl_FragDepth = 0.0;
  }
})";

// Pass 2: flat ground items (polygons and lines) in layer order, depth func ALWAYS.
const char* kFlatVs = R"(#version 330 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec4 aColor;
uniform mat4 uWorldToCam;
uniform mat4 uProj;
out vec3 vColor;
out float vCamZ;
out float vDist;
void main() {
  vec4 pc = uWorldToCam * vec4(aPos, 1.0);
  vColor = aColor.rgb;
  vCamZ = pc.z;
  vDist = length(pc.xyz);
  gl_Position = uProj * pc;
})";
const char* kFlatFsTail = R"(
in vec3 vColor;
in float vCamZ;
in float vDist;
layout(location = 0) out vec4 outColor;
layout(location = 1) out float outDepth;
void main() {
  outColor = vec4(fogged(vColor * lightOf(vec3(0.0, 0.0, 1.0)), vDist), 1.0);
  outDepth = vCamZ;
})";

// Pass 3: instanced unit meshes. Instance a = (x, y, z0, heading), b = (sx, sy, sz, flags).
const char* kLitVs = R"(#version 330 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec4 iA;
layout(location = 3) in vec4 iB;
layout(location = 4) in vec4 iColor;
uniform mat4 uWorldToCam;
uniform mat4 uProj;
out vec3 vColor;
out vec3 vNormal;
out float vLocalZ;
out float vFlags;
out float vCamZ;
out float vDist;
void main() {
  float c = cos(iA.w), s = sin(iA.w);
  vec3 p = aPos * iB.xyz;
  vec3 w = vec3(c * p.x - s * p.y + iA.x, s * p.x + c * p.y + iA.y, p.z + iA.z);
  vec3 n = aNormal / iB.xyz;  // inverse-transpose of the scale
  vNormal = normalize(vec3(c * n.x - s * n.y, s * n.x + c * n.y, n.z));
  vec4 pc = uWorldToCam * vec4(w, 1.0);
  vColor = iColor.rgb;
  vLocalZ = aPos.z;
  vFlags = iB.w;
  vCamZ = pc.z;
  vDist = length(pc.xyz);
  gl_Position = uProj * pc;
})";
const char* kLitFsTail = R"(
in vec3 vColor;
in vec3 vNormal;
in float vLocalZ;
in float vFlags;
in float vCamZ;
in float vDist;
layout(location = 0) out vec4 outColor;
layout(location = 1) out float outDepth;
void main() {
  vec3 n = normalize(vNormal);
  vec3 base = vColor;
  // Vehicles: a dark glass band round the cabin on the side faces reads as a car at low resolution.
  if (vFlags > 0.5 && vFlags < 1.5 && abs(n.z) < 0.5 && vLocalZ > 0.58 && vLocalZ < 0.86) {
    base = base * 0.25 + vec3(0.05, 0.07, 0.10);
  }
  // Lit signal lamps (flags 2) glow: their colour is not shaded.
  outColor = vec4(fogged(vFlags > 1.5 ? base : base * lightOf(n), vDist), 1.0);
  outDepth = vCamZ;
})";

std::string fragment(const char* tail) {
  return std::string("#version 330 core\n") + kLightGlsl + tail;
}

// FNV-1a over the bytes that define the static ground mesh.
struct Hasher : td::engine::Fnv1a {
  void points(const std::vector<Eigen::Vector2d>& pts) {
    value(pts.size());
    if (!pts.empty()) bytes(pts.data(), pts.size() * sizeof(Eigen::Vector2d));
  }
};

uint64_t staticHash(const WorldSnapshot& w) {
  Hasher h;
  h.value(w.ground.size());
  for (const auto& g : w.ground) {
    h.points(g.points);
    h.value(g.color.r), h.value(g.color.g), h.value(g.color.b), h.value(g.layer);
  }
  h.value(w.lines.size());
  for (const auto& l : w.lines) {
    h.points(l.points);
    h.value(l.width), h.value(l.dashLength), h.value(l.gapLength), h.value(l.layer);
    h.value(l.color.r), h.value(l.color.g), h.value(l.color.b);
  }
  return h.h;
}

struct FlatVertex {
  float x, y, z;
  uint8_t r, g, b, a;
};
static_assert(sizeof(FlatVertex) == 16, "packed flat vertex");

struct Instance {
  float a[4];
  float b[4];
  uint8_t rgba[4];
};
static_assert(sizeof(Instance) == 36, "packed instance");

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0, instances = 0;
  GLsizei indexCount = 0;
  GLsizeiptr instanceCapacity = 0;  // bytes allocated in `instances`, grown on demand
};

Eigen::Vector3f rgbf(const Rgb& c) {
  return Eigen::Vector3f(c.r, c.g, c.b) / 255.0f;
}

void validateCamera(const CameraModel& cam) {
  const std::string who = "sensor renderer: camera '" + cam.name + "'";
  if (cam.width <= 0 || cam.height <= 0 || cam.width > kMaxSize || cam.height > kMaxSize) {
    throw Error(who + " has bad size " + std::to_string(cam.width) + "x" +
                std::to_string(cam.height) + " (must be 1.." + std::to_string(kMaxSize) + ")");
  }
  const Eigen::Matrix3d& K = cam.K;
  if (!K.allFinite() || !(K(0, 0) > 0) || !(K(1, 1) > 0) || K(1, 0) != 0 || K(2, 0) != 0 ||
      K(2, 1) != 0 || K(2, 2) != 1) {
    throw Error(who + ": K must be [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0");
  }
  const Eigen::Matrix3d R = cam.camToEgo.block<3, 3>(0, 0);
  if (!cam.camToEgo.allFinite() ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    throw Error(who + ": camToEgo rotation is not a proper rotation");
  }
}

class OsmesaCameraRenderer final : public CameraRenderer {
 public:
  uint64_t staticUploads() const { return m_staticUploads; }

  OsmesaCameraRenderer() {
    td::render::gl::LoaderRestore restore;
    gl::ContextOptions o;
    o.width = 1;
    o.height = 1;
    o.glMajor = 3;
    o.glMinor = 3;
    m_ctx = gl::makeOsmesaContext(o);
    if (glClipControl == nullptr) {
      throw Error("sensor renderer: OpenGL context " + m_ctx->glVersion() +
                  " lacks glClipControl (GL 4.5 / ARB_clip_control), needed for reversed-Z depth");
    }
    m_skyProg = gl::buildProgram("sensor sky/ground", kSkyVs, fragment(kSkyFsTail));
    m_flatProg = gl::buildProgram("sensor ground items", kFlatVs, fragment(kFlatFsTail));
    m_litProg = gl::buildProgram("sensor objects", kLitVs, fragment(kLitFsTail));
    glGenVertexArrays(1, &m_emptyVao);

    glGenVertexArrays(1, &m_groundVao);
    glGenBuffers(1, &m_groundVbo);
    glBindVertexArray(m_groundVao);
    glBindBuffer(GL_ARRAY_BUFFER, m_groundVbo);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(FlatVertex), nullptr);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(FlatVertex),
                          reinterpret_cast<void*>(offsetof(FlatVertex, r)));
    glEnableVertexAttribArray(1);

    uploadMesh(m_box, sensor::makeUnitBox());
    uploadMesh(m_cylinder, sensor::makeUnitCylinder(16));
    uploadMesh(m_sphere, sensor::makeUnitSphere(8, 14));
    glBindVertexArray(0);
    gl::checkGlError("sensor renderer setup");
  }

  ~OsmesaCameraRenderer() override {
    try {
      td::render::gl::LoaderRestore restore;
      m_ctx->makeCurrent();
      for (GpuMesh* m : {&m_box, &m_cylinder, &m_sphere}) {
        glDeleteBuffers(1, &m->vbo), glDeleteBuffers(1, &m->ibo), glDeleteBuffers(1, &m->instances);
        glDeleteVertexArrays(1, &m->vao);
      }
      glDeleteBuffers(1, &m_groundVbo);
      glDeleteVertexArrays(1, &m_groundVao);
      glDeleteVertexArrays(1, &m_emptyVao);
      releaseTarget();
      glDeleteProgram(m_skyProg), glDeleteProgram(m_flatProg), glDeleteProgram(m_litProg);
    } catch (...) {
      // Destroying the context below frees everything anyway.
    }
  }

  CameraImage render(const WorldSnapshot& world, const td::engine::Pose2& egoPose,
                     const CameraModel& camera) override {
    validateCamera(camera);
    std::lock_guard<std::mutex> lock(m_mutex);
    td::render::gl::LoaderRestore restore;
    m_ctx->makeCurrent();
    const int W = camera.width, H = camera.height;
    ensureTarget(W, H);
    ensureStatic(world, egoPose);

    // worldFromCam = worldFromEgo * camToEgo, in doubles, shifted to the static origin.
    Eigen::Matrix4d worldFromEgo = Eigen::Matrix4d::Identity();
    const double c = std::cos(egoPose.heading), s = std::sin(egoPose.heading);
    worldFromEgo.block<2, 2>(0, 0) << c, -s, s, c;
    worldFromEgo(0, 3) = egoPose.x - m_origin.x();
    worldFromEgo(1, 3) = egoPose.y - m_origin.y();
    const Eigen::Matrix4d worldFromCam = worldFromEgo * camera.camToEgo;
    Eigen::Matrix4d camFromWorld = Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d Rwc = worldFromCam.block<3, 3>(0, 0);
    camFromWorld.block<3, 3>(0, 0) = Rwc.transpose();
    camFromWorld.block<3, 1>(0, 3) = -Rwc.transpose() * worldFromCam.block<3, 1>(0, 3);

    // Pinhole K as a clip matrix (see the header): x_ndc = 2 (u + 0.5) / W - 1 and the OpenCV row v
    // maps to GL window y = v + 0.5, so glReadPixels' first row is the image's top row. Reversed Z
    // with an infinite far plane: z_clip = near, w = z, so window depth = near / z (glClipControl
    // ZERO_TO_ONE), clear 0, test GREATER.
    const Eigen::Matrix3d& K = camera.K;
    Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
    P(0, 0) = 2.0 * K(0, 0) / W;
    P(0, 1) = 2.0 * K(0, 1) / W;
    P(0, 2) = 2.0 * (K(0, 2) + 0.5) / W - 1.0;
    P(1, 1) = 2.0 * K(1, 1) / H;
    P(1, 2) = 2.0 * (K(1, 2) + 0.5) / H - 1.0;
    P(2, 3) = kNear;
    P(3, 2) = 1.0;
    const Eigen::Matrix4f Pf = P.cast<float>(), Vf = camFromWorld.cast<float>();
    const Eigen::Matrix3f Kinv = K.inverse().cast<float>(), Rf = Rwc.cast<float>();
    const Eigen::Vector3f camPos = worldFromCam.block<3, 1>(0, 3).cast<float>();
    const Eigen::Vector3f fog = rgbf(world.skyHorizon);

    glBindFramebuffer(GL_FRAMEBUFFER, m_fbo);
    glViewport(0, 0, W, H);
    glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glClearDepth(0.0);
    glClear(GL_DEPTH_BUFFER_BIT);

    // Pass 1: sky and the infinite ground plane on every pixel.
    glDisable(GL_CULL_FACE);
    glDepthFunc(GL_ALWAYS);
    glUseProgram(m_skyProg);
    glUniformMatrix3fv(loc(m_skyProg, "uKinv"), 1, GL_FALSE, Kinv.data());
    glUniformMatrix3fv(loc(m_skyProg, "uCamToWorld"), 1, GL_FALSE, Rf.data());
    glUniform3fv(loc(m_skyProg, "uCamPos"), 1, camPos.data());
    glUniform3fv(loc(m_skyProg, "uGround"), 1, rgbf(world.groundColor).data());
    glUniform3fv(loc(m_skyProg, "uSkyTop"), 1, rgbf(world.skyTop).data());
    glUniform3fv(loc(m_skyProg, "uSkyHorizon"), 1, fog.data());
    glUniform1f(loc(m_skyProg, "uNear"), kNear);
    setFog(m_skyProg, fog);
    glBindVertexArray(m_emptyVao);
    glDrawArrays(GL_TRIANGLES, 0, 3);

    // Pass 2: ground polygons and lines, painter's order (all coplanar with the ground).
    if (m_groundVertexCount > 0) {
      glUseProgram(m_flatProg);
      glUniformMatrix4fv(loc(m_flatProg, "uWorldToCam"), 1, GL_FALSE, Vf.data());
      glUniformMatrix4fv(loc(m_flatProg, "uProj"), 1, GL_FALSE, Pf.data());
      setFog(m_flatProg, fog);
      glBindVertexArray(m_groundVao);
      glDrawArrays(GL_TRIANGLES, 0, m_groundVertexCount);
    }

    // Pass 3: solid objects, depth-tested against the ground. The v -> window-y mapping mirrors the
    // image vertically, so outward faces (CCW seen from outside) arrive clockwise in window space.
    glDepthFunc(GL_GREATER);
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
    glFrontFace(GL_CW);
    glUseProgram(m_litProg);
    glUniformMatrix4fv(loc(m_litProg, "uWorldToCam"), 1, GL_FALSE, Vf.data());
    glUniformMatrix4fv(loc(m_litProg, "uProj"), 1, GL_FALSE, Pf.data());
    setFog(m_litProg, fog);
    drawInstances(m_box, boxInstances(world));
    drawInstances(m_cylinder, cylinderInstances(world));
    drawInstances(m_sphere, sphereInstances(world));
    glBindVertexArray(0);

    CameraImage img;
    img.width = W;
    img.height = H;
    img.rgb.resize(static_cast<size_t>(W) * H * 3);
    img.depth.resize(static_cast<size_t>(W) * H);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, W, H, GL_RGB, GL_UNSIGNED_BYTE, img.rgb.data());
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(0, 0, W, H, GL_RED, GL_FLOAT, img.depth.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    gl::checkGlError("sensor renderer render()");
    return img;
  }

 private:
  static GLint loc(GLuint prog, const char* name) { return glGetUniformLocation(prog, name); }

  void setFog(GLuint prog, const Eigen::Vector3f& fog) {
    glUniform3fv(loc(prog, "uFogColor"), 1, fog.data());
    glUniform1f(loc(prog, "uFogDensity"), kFogDensity);
  }

  void uploadMesh(GpuMesh& g, const sensor::UnitMesh& m) {
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.vertices.size() * sizeof(float)),
                 m.vertices.data(), GL_STATIC_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<void*>(3 * sizeof(float)));
    glEnableVertexAttribArray(1);
    glGenBuffers(1, &g.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.indices.size() * 4),
                 m.indices.data(), GL_STATIC_DRAW);
    g.indexCount = static_cast<GLsizei>(m.indices.size());
    glGenBuffers(1, &g.instances);
    glBindBuffer(GL_ARRAY_BUFFER, g.instances);
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(Instance), nullptr);
    glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, sizeof(Instance),
                          reinterpret_cast<void*>(offsetof(Instance, b)));
    glVertexAttribPointer(4, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Instance),
                          reinterpret_cast<void*>(offsetof(Instance, rgba)));
    for (GLuint a = 2; a <= 4; ++a) {
      glEnableVertexAttribArray(a);
      glVertexAttribDivisor(a, 1);
    }
  }

  void drawInstances(GpuMesh& g, const std::vector<Instance>& inst) {
    if (inst.empty()) return;
    glBindVertexArray(g.vao);
    glBindBuffer(GL_ARRAY_BUFFER, g.instances);
    const auto bytes = static_cast<GLsizeiptr>(inst.size() * sizeof(Instance));
    if (bytes > g.instanceCapacity) {
      glBufferData(GL_ARRAY_BUFFER, bytes, inst.data(), GL_STREAM_DRAW);
      g.instanceCapacity = bytes;
    } else {
      glBufferSubData(GL_ARRAY_BUFFER, 0, bytes, inst.data());
    }
    glDrawElementsInstanced(GL_TRIANGLES, g.indexCount, GL_UNSIGNED_INT, nullptr,
                            static_cast<GLsizei>(inst.size()));
  }

  Instance instance(double x, double y, double z0, double heading, double sx, double sy, double sz,
                    float flags, const Rgb& c) const {
    Instance i;
    const float a[4] = {float(x - m_origin.x()), float(y - m_origin.y()), float(z0),
                        float(heading)};
    const float b[4] = {float(sx), float(sy), float(sz), flags};
    std::memcpy(i.a, a, sizeof a);
    std::memcpy(i.b, b, sizeof b);
    i.rgba[0] = c.r, i.rgba[1] = c.g, i.rgba[2] = c.b, i.rgba[3] = 255;
    return i;
  }

  std::vector<Instance> boxInstances(const WorldSnapshot& w) const {
    std::vector<Instance> out;
    out.reserve(w.boxes.size());
    for (const Box& b : w.boxes) {
      if (!(b.length > 0 && b.width > 0 && b.height > 0)) continue;  // nothing to draw
      out.push_back(instance(b.pose.x, b.pose.y, b.z0, b.pose.heading, b.length, b.width, b.height,
                             b.kind == BoxKind::kVehicle ? 1.0f : (b.kind == BoxKind::kLamp ? 2.0f : 0.0f),
                             b.color));
    }
    return out;
  }
  std::vector<Instance> cylinderInstances(const WorldSnapshot& w) const {
    std::vector<Instance> out;
    out.reserve(w.cylinders.size());
    for (const Cylinder& c : w.cylinders) {
      if (!(c.radius > 0 && c.height > 0)) continue;
      out.push_back(
          instance(c.center.x(), c.center.y(), c.z0, 0, c.radius, c.radius, c.height, 0, c.color));
    }
    return out;
  }
  std::vector<Instance> sphereInstances(const WorldSnapshot& w) const {
    std::vector<Instance> out;
    out.reserve(w.spheres.size());
    for (const Sphere& s : w.spheres) {
      if (!(s.radius > 0)) continue;
      out.push_back(instance(s.center.x(), s.center.y(), s.center.z(), 0, s.radius, s.radius,
                             s.radius, 0, s.color));
    }
    return out;
  }

  // Re-triangulates and uploads the ground items only when their content changed.
  void ensureStatic(const WorldSnapshot& w, const td::engine::Pose2& ego) {
    const uint64_t h = staticHash(w);
    if (m_hasStatic && h == m_staticHash) return;
    // Float vertices relative to an origin near the data keep millimetre precision far from (0, 0).
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const auto& g : w.ground)
      for (const auto& p : g.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    for (const auto& l : w.lines)
      for (const auto& p : l.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    m_origin = (lo.x() <= hi.x()) ? Eigen::Vector2d(std::round(0.5 * (lo + hi).x()),
                                                    std::round(0.5 * (lo + hi).y()))
                                  : Eigen::Vector2d(std::round(ego.x), std::round(ego.y));

    // Layer order: ascending layer, polygons before lines on a tie, then input order.
    struct Item {
      int layer, kind;
      size_t index;
    };
    std::vector<Item> items;
    for (size_t i = 0; i < w.ground.size(); ++i) items.push_back({w.ground[i].layer, 0, i});
    for (size_t i = 0; i < w.lines.size(); ++i) items.push_back({w.lines[i].layer, 1, i});
    std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
      return a.layer != b.layer ? a.layer < b.layer : a.kind < b.kind;
    });

    std::vector<FlatVertex> verts;
    std::vector<Eigen::Vector2d> lineTris;
    auto emit = [&](const Eigen::Vector2d& p, float z, const Rgb& c) {
      verts.push_back(
          {float(p.x() - m_origin.x()), float(p.y() - m_origin.y()), z, c.r, c.g, c.b, 255});
    };
    for (const Item& it : items) {
      if (it.kind == 0) {
        const GroundPolygon& g = w.ground[it.index];
        for (const auto& t : sensor::triangulatePolygon(g.points))
          for (int k : t) emit(g.points[k], 0.0f, g.color);
      } else {
        const GroundLine& l = w.lines[it.index];
        lineTris.clear();
        sensor::appendLineTriangles(l, lineTris);
        for (const auto& p : lineTris) emit(p, kLineLift, l.color);
      }
    }
    glBindBuffer(GL_ARRAY_BUFFER, m_groundVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(verts.size() * sizeof(FlatVertex)),
                 verts.empty() ? nullptr : verts.data(), GL_STATIC_DRAW);
    m_groundVertexCount = static_cast<GLsizei>(verts.size());
    m_staticHash = h;
    m_hasStatic = true;
    ++m_staticUploads;
  }

  void ensureTarget(int w, int h) {
    if (m_fbo != 0 && w == m_targetW && h == m_targetH) return;
    releaseTarget();
    glGenFramebuffers(1, &m_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, m_fbo);
    glGenRenderbuffers(3, m_rbo);
    const GLenum formats[3] = {GL_RGBA8, GL_R32F, GL_DEPTH_COMPONENT32F};
    const GLenum points[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_DEPTH_ATTACHMENT};
    for (int i = 0; i < 3; ++i) {
      glBindRenderbuffer(GL_RENDERBUFFER, m_rbo[i]);
      glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, points[i], GL_RENDERBUFFER, m_rbo[i]);
    }
    const GLenum draw[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glDrawBuffers(2, draw);
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw Error("sensor renderer: framebuffer " + std::to_string(w) + "x" + std::to_string(h) +
                  " incomplete (status " + std::to_string(status) + ")");
    }
    m_targetW = w;
    m_targetH = h;
  }

  void releaseTarget() {
    if (m_fbo == 0) return;
    glDeleteFramebuffers(1, &m_fbo);
    glDeleteRenderbuffers(3, m_rbo);
    m_fbo = 0;
  }

  std::mutex m_mutex;
  std::unique_ptr<gl::GlContext> m_ctx;
  GLuint m_skyProg = 0, m_flatProg = 0, m_litProg = 0;
  GLuint m_emptyVao = 0, m_groundVao = 0, m_groundVbo = 0;
  GLsizei m_groundVertexCount = 0;
  GpuMesh m_box, m_cylinder, m_sphere;
  GLuint m_fbo = 0, m_rbo[3] = {0, 0, 0};
  int m_targetW = 0, m_targetH = 0;
  bool m_hasStatic = false;
  uint64_t m_staticHash = 0;
  uint64_t m_staticUploads = 0;
  Eigen::Vector2d m_origin{0, 0};
};

}  // namespace

uint64_t sensorStaticUploads(const CameraRenderer& renderer) {
  const auto* r = dynamic_cast<const OsmesaCameraRenderer*>(&renderer);
  return r ? r->staticUploads() : 0;
}

std::unique_ptr<CameraRenderer> makeOsmesaCameraRenderer() {
  return std::make_unique<OsmesaCameraRenderer>();
}

}  // namespace td::render
