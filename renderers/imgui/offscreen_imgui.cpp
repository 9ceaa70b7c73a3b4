// GL textures for views and the off-screen ImGui renderer (OSMesa + ImGui, no window).
#include <utility>

#include "engine/core/error.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::render::imgui {

GlTexture::GlTexture(const uint8_t* pixels, int width, int height, int channels, bool nearest)
    : m_width(width), m_height(height) {
  if (width <= 0 || height <= 0 || (channels != 3 && channels != 4))
    throw td::engine::Error("texture: bad image " + std::to_string(width) + "x" +
                            std::to_string(height) + "x" + std::to_string(channels));
  GLuint id = 0;
  glGenTextures(1, &id);
  m_id = id;
  glBindTexture(GL_TEXTURE_2D, id);
  const GLint filter = nearest ? GL_NEAREST : GL_LINEAR;
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);  // RGB rows are not 4-byte aligned in general
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, channels == 3 ? GL_RGB : GL_RGBA,
               GL_UNSIGNED_BYTE, pixels);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
}

GlTexture::~GlTexture() {
  if (m_id) {
    GLuint id = m_id;
    glDeleteTextures(1, &id);
  }
}

GlTexture& GlTexture::operator=(GlTexture&& o) noexcept {
  if (this != &o) {
    if (m_id) {
      GLuint id = m_id;
      glDeleteTextures(1, &id);
    }
    m_id = std::exchange(o.m_id, 0u);
    m_width = o.m_width;
    m_height = o.m_height;
  }
  return *this;
}

OffscreenImGui::OffscreenImGui(int width, int height) {
  gl::ContextOptions opt;
  opt.width = width;
  opt.height = height;
  m_gl = gl::makeOsmesaContext(opt);
  m_gl->makeCurrent();
  IMGUI_CHECKVERSION();
  ImGuiContext* previous = ImGui::GetCurrentContext();
  m_imgui = ImGui::CreateContext();
  ImGui::SetCurrentContext(m_imgui);
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // a figure renderer never writes imgui.ini
  io.LogFilename = nullptr;
  io.DisplaySize = ImVec2(float(width), float(height));
  io.Fonts->AddFontDefault();
  if (!gl3Init("#version 330 core"))
    throw td::engine::Error("ImGui OpenGL3 backend failed to initialise");
  if (previous) ImGui::SetCurrentContext(previous);
}

OffscreenImGui::~OffscreenImGui() {
  m_gl->makeCurrent();
  ImGuiContext* previous = ImGui::GetCurrentContext();
  ImGui::SetCurrentContext(m_imgui);
  gl3Shutdown();
  ImGui::DestroyContext(m_imgui);
  if (previous && previous != m_imgui) ImGui::SetCurrentContext(previous);
}

void OffscreenImGui::makeCurrent() {
  m_gl->makeCurrent();
  ImGui::SetCurrentContext(m_imgui);
}

Image8 OffscreenImGui::render(int width, int height, const std::function<void(ImDrawList&)>& draw,
                              ImU32 clearColor) {
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
    throw td::engine::Error("figure size " + std::to_string(width) + "x" + std::to_string(height) +
                            " is out of range (1..16384)");
  makeCurrent();
  if (m_gl->width() != width || m_gl->height() != height) m_gl->resize(width, height);
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(float(width), float(height));
  io.DeltaTime = 1.0f / 60.0f;
  gl3NewFrame();
  ImGui::NewFrame();
  try {
    draw(*ImGui::GetBackgroundDrawList());
  } catch (...) {
    ImGui::EndFrame();  // leave the context ready for the next frame, then report the failure
    throw;
  }
  ImGui::Render();
  glViewport(0, 0, width, height);
  const ImVec4 c = ImGui::ColorConvertU32ToFloat4(clearColor);
  glClearColor(c.x, c.y, c.z, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  gl3RenderDrawData(ImGui::GetDrawData());
  m_gl->swapBuffers();
  const auto rgba = m_gl->readRgba();
  Image8 out;
  out.width = width;
  out.height = height;
  out.channels = 3;
  out.pixels.resize(size_t(width) * height * 3);
  for (size_t i = 0, n = size_t(width) * height; i < n; ++i)
    for (int ch = 0; ch < 3; ++ch) out.pixels[i * 3 + ch] = rgba[i * 4 + ch];
  return out;
}

}  // namespace td::render::imgui
