// GLFW window context under xvfb-run, and switching one process between GLFW and OSMesa contexts.
#include <gtest/gtest.h>

#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/gl_context.hpp"
#include "tests/renderers/gl_test_util.hpp"

namespace td::render {
namespace {

using test::pixel;

void drawAndCheck(gl::GlContext& ctx) {
  ctx.makeCurrent();
  const int w = ctx.width(), h = ctx.height();
  ASSERT_GT(w, 8);
  ASSERT_GT(h, 8);
  glViewport(0, 0, w, h);
  glClearColor(0, 0, 1, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  test::drawTriangle({-1, -1, 1, -1, -1, 1}, {1, 0, 0});
  const auto rgba = ctx.readRgba();
  ASSERT_EQ(rgba.size(), static_cast<size_t>(w) * h * 4);
  EXPECT_EQ(pixel(rgba, w, 1, h - 2), (std::array<int, 4>{255, 0, 0, 255})) << ctx.kindName();
  EXPECT_EQ(pixel(rgba, w, w - 2, 1)[2], 255)
      << ctx.kindName();  // top-right keeps the clear colour
  // Quarter width: red at the bottom, clear at the top; a vertically flipped readback swaps them.
  EXPECT_EQ(pixel(rgba, w, w / 4, h - 2)[0], 255) << ctx.kindName();
  EXPECT_EQ(pixel(rgba, w, w / 4, 1)[0], 0) << ctx.kindName();
}

TEST(GlfwContext, WindowAndOsmesaInOneProcess) {
  gl::ContextOptions o;
  o.width = 48;
  o.height = 32;
  o.visible = false;
  auto window = gl::makeContext("glfw", o);
  EXPECT_EQ(window->kind(), gl::ContextKind::kGlfw);
  EXPECT_NE(window->nativeWindow(), nullptr);
  drawAndCheck(*window);
  EXPECT_EQ(gl::loadedSource(), "glfw");

  auto off = gl::makeContext("osmesa", o);
  EXPECT_EQ(gl::loadedSource(), "osmesa");
  drawAndCheck(*off);
  drawAndCheck(*window);  // back to the window: the loader must switch to libGL's entry points
  EXPECT_EQ(gl::loadedSource(), "glfw");
}

}  // namespace
}  // namespace td::render
