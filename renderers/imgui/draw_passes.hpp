// Two passes over a finished ImGui frame (ImDrawData) before the GL backend draws it, for a
// software rasteriser (Mesa's llvmpipe, where the studio frame's cost is the pixels shaded):
// opaque images become plain copies into the framebuffer, and window backgrounds with only the
// clear colour beneath are dropped. Both keep the pixels exactly; without the passes the same
// draw lists draw the same frame through the backend alone (off-screen renders, figure exports).
#pragma once
#include <imgui.h>

#include <cstdint>
#include <string>
#include <unordered_map>

namespace td::render::imgui {

// An empty RGBA8 texture to render into and copy from 1:1 (the render cache's canvases, the window
// copies): nearest filtering and clamped edges, since it is drawn onto the same pixel grid it was
// rendered on. Needs a current GL context; bound to GL_TEXTURE_2D on return.
unsigned newRenderTexture(int width, int height);
// Deletes `texture` (0 is ignored) and sets it to 0.
void deleteRenderTexture(unsigned& texture);

// An opaque RGBA8 texture of `width` x `height` texels whose rows run top-down (row 0 is the top
// of the image, the memory order of a window's framebuffer), drawn 1:1 with its top-left at `pos`
// under the current clip rectangle. Without blending; drawn by the backend as a textured quad, or
// copied by copyOpaqueImagesFirst.
void addOpaqueImage(ImDrawList& dl, ImTextureID texture, ImVec2 pos, int width, int height);

// What is drawn between begin and end is a background of exactly the frame's clear colour: a
// frame that has nothing else beneath it may skip it (dropRedundantBackgrounds).
void beginClearColouredBackground(ImDrawList& dl);
void endClearColouredBackground(ImDrawList& dl);

// Drops the marked backgrounds under which nothing was drawn earlier in `data` (the framebuffer
// there still holds the clear colour they would paint). Returns how many were dropped.
int dropRedundantBackgrounds(ImDrawData& data);

// Copies opaque images (addOpaqueImage) into the currently bound draw framebuffer (of the frame's
// display size) before the frame is drawn, and removes their quads from `data`: each one
// that nothing drawn earlier in `data` overlaps (so drawing it first changes no pixel) and whose
// placement and clip rectangle are whole pixels. llvmpipe does such a copy as a memory copy
// (glBlitFramebuffer between resources of one format, no scaling, no scissor; the texture's
// top-down rows matching the window framebuffer's), instead of shading every pixel of a quad.
// Call after the clear, with the GL state the backend sets up anyway; leaves the scissor test off.
class OpaqueImageCopier {
 public:
  OpaqueImageCopier() = default;
  ~OpaqueImageCopier();  // needs the GL context it copied in to be current
  OpaqueImageCopier(const OpaqueImageCopier&) = delete;
  OpaqueImageCopier& operator=(const OpaqueImageCopier&) = delete;
  // Returns how many images were copied; those left are drawn by the backend as quads.
  int copyOpaqueImagesFirst(ImDrawData& data);

  // With `on`, copyOpaqueImagesFirst also copies windows: a top-level window's draw list with its
  // child windows' (named "<window>/..."), drawn with the font texture only, over nothing drawn
  // earlier, whose lists are byte for byte those of the previous frame is drawn from a texture
  // made when they stopped changing (rendered on `clearColour`, the frame's clear). A scene list
  // or a metrics table repeats its glyphs frame after frame; on llvmpipe a copy of their pixels
  // is a memory copy, drawing them shades every glyph again. Off: the textures are freed.
  void cacheUnchangedWindows(bool on, const ImVec4& clearColour);
  int windowsCopied() const { return m_windowsCopied; }  // by the last copyOpaqueImagesFirst

 private:
  struct Window {
    unsigned texture = 0;  // the window's pixels over the clear colour, rows top-down
    int width = 0, height = 0;
    uint64_t drawn = 0;     // hash of the lists the texture shows
    uint64_t previous = 0;  // hash of the lists of the previous frame
    bool seen = false;
  };
  void renderWindow(Window& w, ImDrawList* const* lists, int count, int x0, int y0, int width,
                    int height);
  void freeWindows();

  unsigned m_readFbo = 0, m_drawFbo = 0, m_copyFbo = 0, m_scratch = 0;
  int m_scratchWidth = 0, m_scratchHeight = 0;
  bool m_cacheWindows = false;
  ImVec4 m_clear{0, 0, 0, 1};
  std::unordered_map<std::string, Window> m_windows;
  int m_windowsCopied = 0;
};

}  // namespace td::render::imgui
