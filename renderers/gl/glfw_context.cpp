// On-screen OpenGL core-profile context in a GLFW window (X11; under xvfb-run in tests).
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <mutex>
#include <string>
#include <vector>

#include "engine/core/error.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/gl_context.hpp"

namespace td::render::gl {
namespace {

std::mutex g_glfwMutex;
int g_glfwUsers = 0;
std::string g_glfwLastError;

void onGlfwError(int code, const char* text) {
  g_glfwLastError = std::string(text ? text : "?") + " (code " + std::to_string(code) + ")";
}

void* glfwLookup(const char* name) {
  return reinterpret_cast<void*>(glfwGetProcAddress(name));
}

class GlfwContext final : public GlContext {
 public:
  explicit GlfwContext(const ContextOptions& o) {
    {
      std::lock_guard<std::mutex> lock(g_glfwMutex);
      glfwSetErrorCallback(&onGlfwError);
      if (g_glfwUsers == 0 && !glfwInit()) {
        throw td::engine::Error(
            "GLFW: cannot initialise (no display? set DISPLAY or use --gl osmesa): " +
            g_glfwLastError);
      }
      ++g_glfwUsers;
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, o.glMajor);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, o.glMinor);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_VISIBLE, o.visible ? GLFW_TRUE : GLFW_FALSE);
    m_window = glfwCreateWindow(o.width, o.height, o.title.c_str(), nullptr, nullptr);
    if (m_window == nullptr) {
      release();
      throw td::engine::Error("GLFW: cannot create a " + std::to_string(o.glMajor) + "." +
                              std::to_string(o.glMinor) +
                              " core-profile window: " + g_glfwLastError);
    }
    makeCurrent();
    glfwSwapInterval(o.vsync ? 1 : 0);
  }

  ~GlfwContext() override {
    if (m_window != nullptr) glfwDestroyWindow(m_window);
    release();
  }

  ContextKind kind() const override { return ContextKind::kGlfw; }

  void makeCurrent() override {
    glfwMakeContextCurrent(m_window);
    loadGl(&glfwLookup, "glfw");
  }

  int width() const override {
    int w = 0, h = 0;
    glfwGetFramebufferSize(m_window, &w, &h);
    return w;
  }
  int height() const override {
    int w = 0, h = 0;
    glfwGetFramebufferSize(m_window, &w, &h);
    return h;
  }

  void resize(int width, int height) override { glfwSetWindowSize(m_window, width, height); }

  std::vector<uint8_t> readRgba() override {
    const int w = width(), h = height();
    std::vector<uint8_t> bottomUp(static_cast<size_t>(w) * h * 4);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    glReadBuffer(GL_BACK);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, bottomUp.data());
    // GL reads bottom row first; the interface promises top row first.
    std::vector<uint8_t> out(bottomUp.size());
    const size_t row = static_cast<size_t>(w) * 4;
    for (int y = 0; y < h; ++y) {
      std::copy_n(bottomUp.data() + (h - 1 - y) * row, row, out.data() + y * row);
    }
    return out;
  }

  void swapBuffers() override { glfwSwapBuffers(m_window); }
  void pollEvents() override { glfwPollEvents(); }
  bool shouldClose() const override { return glfwWindowShouldClose(m_window) != 0; }
  void* nativeWindow() const override { return m_window; }

 private:
  static void release() {
    std::lock_guard<std::mutex> lock(g_glfwMutex);
    if (--g_glfwUsers == 0) glfwTerminate();
  }

  GLFWwindow* m_window = nullptr;
};

}  // namespace

std::unique_ptr<GlContext> makeGlfwContext(const ContextOptions& options) {
  return std::make_unique<GlfwContext>(options);
}

}  // namespace td::render::gl
