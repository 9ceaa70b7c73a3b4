// glFinish of the calling thread's OSMesa context, fetched from OSMesa itself: the export thread
// waits for its frame outside the frame gate, while the UI thread may have pointed renderers/gl's
// shared function table at GLFW's libGL (studio_export.cpp). Kept apart: GL/osmesa.h cannot share a
// file with renderers/gl/gl_api.hpp.
#include <GL/osmesa.h>

#include "engine/core/error.hpp"

namespace td::app {

void osmesaFinish() {
  using Finish = void (*)();
  static const Finish finish = reinterpret_cast<Finish>(OSMesaGetProcAddress("glFinish"));
  if (finish == nullptr) throw td::engine::Error("OSMesa: no glFinish");
  finish();
}

}  // namespace td::app
