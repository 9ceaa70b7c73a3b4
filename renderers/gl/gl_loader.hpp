// Run-time GL function loading that does not pull in any GL header (safe next to GL/osmesa.h or
// GLFW).
#pragma once
#include <string>

namespace td::render::gl {

// What every context library offers: look a GL entry point up by name (nullptr when unknown).
using ProcLookup = void* (*)(const char* name);

// Fills the function pointers declared in renderers/gl/gl_api.hpp through `lookup`. `source` names
// the library that produced them ("osmesa", "glfw"): OSMesa's and libGL's dispatch tables are
// distinct, so a pointer from one does nothing for a context of the other. The pointers are
// reloaded only when the source changes, which makes this cheap to call on every makeCurrent().
// Throws td::engine::Error naming the missing functions when a required one cannot be found.
void loadGl(ProcLookup lookup, const std::string& source);

// Remembers which library the pointers come from and reloads them from it on destruction, so an
// off-screen renderer can borrow the loader inside a GLFW app without breaking the window's GL
// calls.
class LoaderRestore {
 public:
  LoaderRestore();
  ~LoaderRestore();
  LoaderRestore(const LoaderRestore&) = delete;
  LoaderRestore& operator=(const LoaderRestore&) = delete;

 private:
  ProcLookup m_lookup;
  std::string m_source;
};

// glFinish through the loaded pointers, for files that cannot include gl_api.hpp (OSMesa's).
void finish();

// The source the pointers were last loaded from ("" before the first load).
const std::string& loadedSource();

}  // namespace td::render::gl
