// Context selection by name and the GL queries shared by both context kinds.
#include "renderers/gl/gl_context.hpp"

#include <cstdlib>

#include "engine/core/error.hpp"
#include "renderers/gl/gl_api.hpp"

namespace td::render::gl {

namespace {
std::string glString(GLenum what) {
  if (glGetString == nullptr) return "";
  const auto* s = reinterpret_cast<const char*>(glGetString(what));
  return s ? s : "";
}
}  // namespace

std::string GlContext::glVersion() const {
  return glString(GL_VERSION);
}
std::string GlContext::glRenderer() const {
  return glString(GL_RENDERER);
}

ContextKind parseContextKind(const std::string& name) {
  if (name == "osmesa") return ContextKind::kOsmesa;
  if (name == "glfw") return ContextKind::kGlfw;
  if (name == "auto") {
    const char* display = std::getenv("DISPLAY");
    return (display == nullptr || *display == '\0') ? ContextKind::kOsmesa : ContextKind::kGlfw;
  }
  throw td::engine::UsageError("unknown GL context '" + name + "' (expected glfw, osmesa or auto)");
}

std::unique_ptr<GlContext> makeContext(ContextKind kind, const ContextOptions& options) {
  return kind == ContextKind::kOsmesa ? makeOsmesaContext(options) : makeGlfwContext(options);
}

std::unique_ptr<GlContext> makeContext(const std::string& kindName, const ContextOptions& options) {
  return makeContext(parseContextKind(kindName), options);
}

}  // namespace td::render::gl
