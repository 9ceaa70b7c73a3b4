// Dear ImGui's OpenGL3 renderer bound to our run-time GL loader (works under OSMesa and GLFW), GL
// textures for views, and an off-screen ImGui renderer (OSMesa, no window) that returns RGB pixels.
#pragma once
#include <imgui.h>

#include <cstdint>
#include <functional>
#include <memory>

#include "renderers/color/png_io.hpp"
#include "renderers/gl/gl_context.hpp"

namespace td::render::imgui {

// ImGui's stock OpenGL3 backend compiled against renderers/gl (the copy inside libimgui.a resolves
// GL through libGL/GLX, which never reaches an OSMesa context). The current context must be set.
bool gl3Init(const char* glslVersion = "#version 330 core");
void gl3Shutdown();
void gl3NewFrame();
void gl3RenderDrawData(ImDrawData* data);
// Samples the font atlas nearest instead of bilinear, and draws anti-aliased lines as geometry
// instead of from the atlas's baked line texture (ImGuiStyle::AntiAliasedLinesUseTex off). Call
// after gl3Init, in the ImGui context to change. On llvmpipe bilinear sampling is a fifth of a
// studio frame (docs/results.md, issue 19), and ImGui samples the atlas for every fill and glyph.
// Nearest shows the same pixels as long as every sample lands on a texel centre: fills use the
// white texel's centre, and the default font (ProggyClean, no oversampling, pixel-snapped) drawn at
// its own size puts every glyph texel on one pixel; the baked lines were the one thing sampled
// between texels. Text drawn scaled (another font size) would look blocky: not for figures.
bool gl3UseNearestFontSampling();

// An RGBA8 GL texture usable as an ImTextureID. Needs a current GL context to create and destroy.
class GlTexture {
 public:
  GlTexture() = default;
  // `channels` 3 (RGB) or 4 (RGBA), rows top first; nearest filtering for data grids, linear for
  // photos.
  GlTexture(const uint8_t* pixels, int width, int height, int channels, bool nearest = false);
  explicit GlTexture(const Image8& image, bool nearest = false)
      : GlTexture(image.pixels.data(), image.width, image.height, image.channels, nearest) {}
  ~GlTexture();
  GlTexture(GlTexture&& o) noexcept { *this = std::move(o); }
  GlTexture& operator=(GlTexture&& o) noexcept;
  GlTexture(const GlTexture&) = delete;
  GlTexture& operator=(const GlTexture&) = delete;
  ImTextureID id() const { return reinterpret_cast<ImTextureID>(static_cast<intptr_t>(m_id)); }
  int width() const { return m_width; }
  int height() const { return m_height; }

 private:
  unsigned m_id = 0;
  int m_width = 0, m_height = 0;
};

// Renders ImDrawList content off screen: an OSMesa context, its own ImGui context with the default
// font, no window. The same view calls draw into the studio window's draw lists.
class OffscreenImGui {
 public:
  OffscreenImGui(int width = 640, int height = 480);
  ~OffscreenImGui();
  OffscreenImGui(const OffscreenImGui&) = delete;
  OffscreenImGui& operator=(const OffscreenImGui&) = delete;

  // Makes the GL and ImGui contexts current (call before creating GlTextures).
  void makeCurrent();
  // One frame of `width` x `height` pixels: `draw` fills the background draw list; returns RGB.
  Image8 render(int width, int height, const std::function<void(ImDrawList&)>& draw,
                ImU32 clearColor = IM_COL32(0, 0, 0, 255));

 private:
  std::unique_ptr<gl::GlContext> m_gl;
  ImGuiContext* m_imgui = nullptr;
};

}  // namespace td::render::imgui
