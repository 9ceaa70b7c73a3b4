// One GL-context interface with two implementations (OSMesa off screen, GLFW window), chosen by
// name.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace td::render::gl {

enum class ContextKind { kOsmesa, kGlfw };

// Options for a new context. The GL version asked for is a core profile (4.5 on Mesa's llvmpipe).
struct ContextOptions {
  int width = 640, height = 480;
  std::string title = "TrajDiff";  // window title (GLFW only)
  bool visible = true;             // GLFW only: false creates a hidden window
  bool vsync = true;               // GLFW only
  int glMajor = 3, glMinor = 3;    // the minimum core version accepted
};

// A current-able GL context with a default framebuffer of width() x height() pixels.
class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual ContextKind kind() const = 0;
  std::string kindName() const { return kind() == ContextKind::kOsmesa ? "osmesa" : "glfw"; }

  // Makes this context current on the calling thread and points the GL loader at its library.
  virtual void makeCurrent() = 0;
  virtual int width() const = 0;  // default framebuffer size in pixels
  virtual int height() const = 0;
  // Resizes the default framebuffer (OSMesa: reallocates the client buffer; GLFW: the window).
  virtual void resize(int width, int height) = 0;
  // Reads the default framebuffer back as RGBA8, top row first (width*height*4 bytes).
  virtual std::vector<uint8_t> readRgba() = 0;
  // Presents the frame (GLFW) or waits for GL to finish (OSMesa).
  virtual void swapBuffers() = 0;
  virtual void pollEvents() {}
  virtual bool shouldClose() const { return false; }
  // The GLFWwindow* for a GLFW context (for ImGui's GLFW backend); nullptr for OSMesa.
  virtual void* nativeWindow() const { return nullptr; }

  // GL_VERSION / GL_RENDERER of the current context (call after makeCurrent()).
  std::string glVersion() const;
  std::string glRenderer() const;
};

// Parses "glfw" | "osmesa" | "auto"; auto picks OSMesa when DISPLAY is unset or empty.
// Throws td::engine::UsageError naming the bad value.
ContextKind parseContextKind(const std::string& name);

// Creates (and makes current) a context of the named kind. Throws td::engine::Error when the
// library cannot create it (no display for GLFW, no core profile, ...).
std::unique_ptr<GlContext> makeContext(const std::string& kindName, const ContextOptions& options);
std::unique_ptr<GlContext> makeContext(ContextKind kind, const ContextOptions& options);

std::unique_ptr<GlContext> makeOsmesaContext(const ContextOptions& options);
std::unique_ptr<GlContext> makeGlfwContext(const ContextOptions& options);

}  // namespace td::render::gl
