// OSMesa context tests: core profile, clear colour readback, a triangle's pixels (orientation),
// resize.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "engine/core/error.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/gl_context.hpp"
#include "tests/renderers/gl_test_util.hpp"

namespace td::render {
namespace {

using gl::ContextOptions;
using test::pixel;

std::unique_ptr<gl::GlContext> osmesa(int w, int h) {
  ContextOptions o;
  o.width = w;
  o.height = h;
  return gl::makeContext("osmesa", o);
}

TEST(GlContext, OsmesaIsCoreProfile) {
  auto ctx = osmesa(8, 8);
  EXPECT_EQ(ctx->kind(), gl::ContextKind::kOsmesa);
  EXPECT_EQ(ctx->kindName(), "osmesa");
  EXPECT_EQ(gl::loadedSource(), "osmesa");
  GLint major = 0, minor = 0, mask = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &mask);
  EXPECT_GE(major * 10 + minor, 33) << ctx->glVersion();
  EXPECT_TRUE(mask & GL_CONTEXT_CORE_PROFILE_BIT) << ctx->glVersion();
  EXPECT_FALSE(ctx->glRenderer().empty());
}

TEST(GlContext, ClearColourReadsBack) {
  auto ctx = osmesa(20, 10);
  glViewport(0, 0, 20, 10);
  glClearColor(0.2f, 0.4f, 0.6f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  const auto rgba = ctx->readRgba();
  ASSERT_EQ(rgba.size(), 20u * 10u * 4u);
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 20; ++x) {
      const auto p = pixel(rgba, 20, x, y);
      // 0.2*255 = 51, 0.4*255 = 102, 0.6*255 = 153 (GL rounds to nearest).
      ASSERT_EQ(p[0], 51);
      ASSERT_EQ(p[1], 102);
      ASSERT_EQ(p[2], 153);
      ASSERT_EQ(p[3], 255);
    }
  }
}

// A right triangle filling GL's lower-left half: in a top-row-first image it is the bottom-left.
TEST(GlContext, TrianglePixelsTopRowFirst) {
  const int n = 64;
  auto ctx = osmesa(n, n);
  glViewport(0, 0, n, n);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  test::drawTriangle({-1, -1, 1, -1, -1, 1}, {1, 0, 0});
  const auto rgba = ctx->readRgba();
  // Pixel (x, GL row r) has its centre at (x+0.5, r+0.5): inside iff x + r + 1 < n. Image row y =
  // n-1-r.
  int red = 0, wrong = 0;
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const int r = n - 1 - y;
      const bool isRed = pixel(rgba, n, x, y)[0] == 255;
      red += isRed;
      if (x + r + 1 < n && !isRed) ++wrong;  // strictly inside
      if (x + r + 1 > n && isRed) ++wrong;   // strictly outside
    }
  }
  EXPECT_EQ(wrong, 0);
  // 1 + 2 + ... + 63 strictly inside; the 64 diagonal centres on the edge go either way.
  EXPECT_GE(red, 2016);
  EXPECT_LE(red, 2016 + 64);
  EXPECT_EQ(pixel(rgba, n, 2, n - 3)[0], 255);  // bottom-left is red
  EXPECT_EQ(pixel(rgba, n, 2, 2)[0], 0);        // top-left is not: rows are not flipped
}

TEST(GlContext, ResizeKeepsWorking) {
  auto ctx = osmesa(4, 4);
  ctx->resize(33, 17);
  EXPECT_EQ(ctx->width(), 33);
  EXPECT_EQ(ctx->height(), 17);
  glViewport(0, 0, 33, 17);
  glClearColor(1, 1, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  const auto rgba = ctx->readRgba();
  ASSERT_EQ(rgba.size(), 33u * 17u * 4u);
  EXPECT_EQ(pixel(rgba, 33, 32, 16), (std::array<int, 4>{255, 255, 0, 255}));
  EXPECT_THROW(ctx->resize(0, 5), td::engine::Error);
}

TEST(GlContext, KindByName) {
  EXPECT_EQ(gl::parseContextKind("osmesa"), gl::ContextKind::kOsmesa);
  EXPECT_EQ(gl::parseContextKind("glfw"), gl::ContextKind::kGlfw);
  EXPECT_THROW(gl::parseContextKind("vulkan"), td::engine::UsageError);
  const char* old = std::getenv("DISPLAY");
  const std::string saved = old ? old : "";
  unsetenv("DISPLAY");
  EXPECT_EQ(gl::parseContextKind("auto"), gl::ContextKind::kOsmesa);
  setenv("DISPLAY", ":99", 1);
  EXPECT_EQ(gl::parseContextKind("auto"), gl::ContextKind::kGlfw);
  if (old)
    setenv("DISPLAY", saved.c_str(), 1);
  else
    unsetenv("DISPLAY");
}

TEST(GlContext, GlfwWithoutDisplayFailsClearly) {
  const char* old = std::getenv("DISPLAY");
  const std::string saved = old ? old : "";
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  try {
    gl::makeContext("glfw", ContextOptions{});
    ADD_FAILURE() << "a GLFW context without a display should throw";
  } catch (const td::engine::Error& e) {
    EXPECT_NE(std::string(e.what()).find("GLFW"), std::string::npos) << e.what();
  }
  if (old) setenv("DISPLAY", saved.c_str(), 1);
}

}  // namespace
}  // namespace td::render
