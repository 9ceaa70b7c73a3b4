// Definitions of the run-time loaded GL entry points and the single loader that fills them.
#include "renderers/gl/gl_api.hpp"

#include <string>
#include <vector>

#include "engine/core/error.hpp"

#define TD_GL_REQUIRED(type, name) type tdgl_##name = nullptr;
#define TD_GL_OPTIONAL(type, name) type tdgl_##name = nullptr;
#include "renderers/gl/gl_functions.inc"
#undef TD_GL_REQUIRED
#undef TD_GL_OPTIONAL

namespace td::render::gl {
namespace {
std::string g_source;
ProcLookup g_lookup = nullptr;
}  // namespace

void loadGl(ProcLookup lookup, const std::string& source) {
  if (!source.empty() && source == g_source) return;
  std::vector<std::string> missing;
  // The macros in gl_api.hpp rename glFoo to tdgl_glFoo; #name stringises before expansion, so the
  // lookup uses the real GL name.
#define TD_GL_REQUIRED(type, name)                     \
  tdgl_##name = reinterpret_cast<type>(lookup(#name)); \
  if (tdgl_##name == nullptr) missing.push_back(#name);
#define TD_GL_OPTIONAL(type, name) tdgl_##name = reinterpret_cast<type>(lookup(#name));
#include "renderers/gl/gl_functions.inc"
#undef TD_GL_REQUIRED
#undef TD_GL_OPTIONAL
  if (!missing.empty()) {
    g_source.clear();
    g_lookup = nullptr;
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw td::engine::Error("GL loader (" + source + "): missing entry points: " + list);
  }
  g_source = source;
  g_lookup = lookup;
}

LoaderRestore::LoaderRestore() : m_lookup(g_lookup), m_source(g_source) {}

LoaderRestore::~LoaderRestore() {
  if (m_lookup == nullptr || m_source == g_source) return;
  try {
    loadGl(m_lookup, m_source);
  } catch (...) {
    // It loaded from this very lookup before, so this cannot fail short of memory corruption;
    // a destructor must not throw.
  }
}

void finish() {
  if (glFinish != nullptr) glFinish();
}

const std::string& loadedSource() {
  return g_source;
}

}  // namespace td::render::gl
