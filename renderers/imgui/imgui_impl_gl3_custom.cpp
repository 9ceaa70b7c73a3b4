// Compiles Dear ImGui 1.86's OpenGL3 backend (shipped as source by libimgui-dev) against our GL
// loader. The public names are mapped to td-prefixed ones so the libGL-bound copy inside libimgui.a
// can never be linked in its place.
#include "renderers/gl/gl_api.hpp"

#define IMGUI_IMPL_OPENGL_LOADER_CUSTOM
#define ImGui_ImplOpenGL3_Init tdImGuiGl3_Init
#define ImGui_ImplOpenGL3_Shutdown tdImGuiGl3_Shutdown
#define ImGui_ImplOpenGL3_NewFrame tdImGuiGl3_NewFrame
#define ImGui_ImplOpenGL3_RenderDrawData tdImGuiGl3_RenderDrawData
#define ImGui_ImplOpenGL3_CreateFontsTexture tdImGuiGl3_CreateFontsTexture
#define ImGui_ImplOpenGL3_DestroyFontsTexture tdImGuiGl3_DestroyFontsTexture
#define ImGui_ImplOpenGL3_CreateDeviceObjects tdImGuiGl3_CreateDeviceObjects
#define ImGui_ImplOpenGL3_DestroyDeviceObjects tdImGuiGl3_DestroyDeviceObjects
// The file lives in /usr/share/doc/libimgui-dev/examples/backends (include path set in CMake).
#include "imgui_impl_opengl3.cpp"  // NOLINT(bugprone-suspicious-include)

#include "renderers/imgui/imgui_gl3.hpp"

namespace td::render::imgui {
bool gl3Init(const char* glslVersion) {
  return tdImGuiGl3_Init(glslVersion);
}
void gl3Shutdown() {
  tdImGuiGl3_Shutdown();
}
void gl3NewFrame() {
  tdImGuiGl3_NewFrame();
}
void gl3RenderDrawData(ImDrawData* data) {
  tdImGuiGl3_RenderDrawData(data);
}
}  // namespace td::render::imgui
