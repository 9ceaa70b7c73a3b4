// Off-screen OpenGL core-profile context through OSMesa (llvmpipe): no display, client-memory
// buffer. This file includes GL/osmesa.h (and with it GL/gl.h), so it must not include
// renderers/gl/gl_api.hpp.
#include <GL/osmesa.h>

#include <cstring>
#include <string>
#include <vector>

#include "engine/core/error.hpp"
#include "renderers/gl/gl_context.hpp"
#include "renderers/gl/gl_loader.hpp"

namespace td::render::gl {
namespace {

void* osmesaLookup(const char* name) {
  return reinterpret_cast<void*>(OSMesaGetProcAddress(name));
}

class OsmesaContext final : public GlContext {
 public:
  explicit OsmesaContext(const ContextOptions& o) {
    checkSize(o.width, o.height);
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_STENCIL_BITS,
                           8,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           o.glMajor,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           o.glMinor,
                           0};
    m_ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (m_ctx == nullptr) {
      throw td::engine::Error("OSMesa: cannot create an OpenGL " + std::to_string(o.glMajor) + "." +
                              std::to_string(o.glMinor) + " core-profile context");
    }
    m_width = o.width;
    m_height = o.height;
    m_buffer.assign(static_cast<size_t>(m_width) * m_height * 4, 0);
    makeCurrent();
  }

  ~OsmesaContext() override {
    if (m_ctx != nullptr) OSMesaDestroyContext(m_ctx);
  }

  ContextKind kind() const override { return ContextKind::kOsmesa; }

  void makeCurrent() override {
    if (!OSMesaMakeCurrent(m_ctx, m_buffer.data(), GL_UNSIGNED_BYTE, m_width, m_height)) {
      throw td::engine::Error("OSMesa: OSMesaMakeCurrent failed for " + std::to_string(m_width) +
                              "x" + std::to_string(m_height));
    }
    // Row 0 of the client buffer is the top row, so readRgba() is a plain copy.
    OSMesaPixelStore(OSMESA_Y_UP, 0);
    loadGl(&osmesaLookup, "osmesa");
  }

  int width() const override { return m_width; }
  int height() const override { return m_height; }

  void resize(int width, int height) override {
    checkSize(width, height);
    if (width == m_width && height == m_height) return;
    m_width = width;
    m_height = height;
    m_buffer.assign(static_cast<size_t>(m_width) * m_height * 4, 0);
    makeCurrent();
  }

  std::vector<uint8_t> readRgba() override {
    // Through the loader, never GL/gl.h's glFinish: in a process that also links libGL the plain
    // symbol may resolve to libGL's dispatch, which does nothing for an OSMesa context.
    finish();
    return {m_buffer.begin(), m_buffer.end()};
  }

  void swapBuffers() override { finish(); }

 private:
  static void checkSize(int w, int h) {
    if (w <= 0 || h <= 0 || w > 16384 || h > 16384) {
      throw td::engine::Error("OSMesa: bad framebuffer size " + std::to_string(w) + "x" +
                              std::to_string(h) + " (must be 1..16384)");
    }
  }

  OSMesaContext m_ctx = nullptr;
  int m_width = 0, m_height = 0;
  std::vector<uint8_t> m_buffer;
};

}  // namespace

std::unique_ptr<GlContext> makeOsmesaContext(const ContextOptions& options) {
  return std::make_unique<OsmesaContext>(options);
}

}  // namespace td::render::gl
