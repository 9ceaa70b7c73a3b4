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
bool gl3UseNearestFontSampling() {
  // The font texture is made with the device objects (else on the first gl3NewFrame).
  const ImGui_ImplOpenGL3_Data* bd = ImGui_ImplOpenGL3_GetBackendData();
  if (bd == nullptr) return false;
  if (bd->ShaderHandle == 0 && !tdImGuiGl3_CreateDeviceObjects()) return false;
  const auto font = GLuint(reinterpret_cast<intptr_t>(ImGui::GetIO().Fonts->TexID));
  if (font == 0) return false;
  GLint previous = 0;
  glGetIntegerv(GL_TEXTURE_BINDING_2D, &previous);
  glBindTexture(GL_TEXTURE_2D, font);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, GLuint(previous));
  ImGui::GetStyle().AntiAliasedLinesUseTex = false;
  return true;
}
}  // namespace td::render::imgui
