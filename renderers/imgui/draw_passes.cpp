// Passes over a finished ImGui frame for a software rasteriser (see draw_passes.hpp).
#include "renderers/imgui/draw_passes.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "engine/core/hash.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::render::imgui {

namespace {

// Marker callbacks, recognised by their address. Drawn without the passes, the image marker turns
// blending off for the quad after it (ImDrawCallback_ResetRenderState after the quad restores it);
// the background markers do nothing.
void opaqueImageMarker(const ImDrawList*, const ImDrawCmd*) {
  glDisable(GL_BLEND);
}
void backgroundBeginMarker(const ImDrawList*, const ImDrawCmd*) {}
void backgroundEndMarker(const ImDrawList*, const ImDrawCmd*) {}

struct Box {
  float x0, y0, x1, y1;
  bool overlaps(const Box& o) const {  // a shared area, not a shared edge
    return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1;
  }
  bool empty() const { return !(x0 < x1 && y0 < y1); }
  Box clippedTo(const ImVec4& c) const {
    return {std::max(x0, c.x), std::max(y0, c.y), std::min(x1, c.z), std::min(y1, c.w)};
  }
};

const ImDrawVert& vertex(const ImDrawList& l, const ImDrawCmd& c, unsigned i) {
  return l.VtxBuffer[int(c.VtxOffset + l.IdxBuffer[int(c.IdxOffset + i)])];
}

// Bounding box of triangle `t` of `c`, clipped to its clip rectangle (the scissor).
Box triangleBox(const ImDrawList& l, const ImDrawCmd& c, unsigned t) {
  const ImVec2 a = vertex(l, c, 3 * t).pos, b = vertex(l, c, 3 * t + 1).pos,
               d = vertex(l, c, 3 * t + 2).pos;
  const Box box{std::min({a.x, b.x, d.x}), std::min({a.y, b.y, d.y}), std::max({a.x, b.x, d.x}),
                std::max({a.y, b.y, d.y})};
  return box.clippedTo(c.ClipRect);
}

// True when triangle `t` of `c`, inside its clip rectangle, shares area with `box` (separating
// axes: the box's two and the triangle's three edge normals). A pixel is drawn only where its
// centre lies inside the triangle, so no shared area means no shared pixel; a degenerate
// triangle draws nothing. A resize grip's triangle in a window corner does not touch a canvas
// that its bounding box overlaps.
bool triangleOverlaps(const ImDrawList& l, const ImDrawCmd& c, unsigned t, const Box& box) {
  const Box b = box.clippedTo(c.ClipRect);
  if (b.empty()) return false;
  const ImVec2 v[3] = {vertex(l, c, 3 * t).pos, vertex(l, c, 3 * t + 1).pos,
                       vertex(l, c, 3 * t + 2).pos};
  if (!triangleBox(l, c, t).overlaps(b)) return false;
  const ImVec2 corners[4] = {{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}};
  for (int e = 0; e < 3; ++e) {
    const ImVec2 p = v[e], q = v[(e + 1) % 3], r = v[(e + 2) % 3];
    const float nx = -(q.y - p.y), ny = q.x - p.x;  // a normal of edge p-q
    const float side = nx * (r.x - p.x) + ny * (r.y - p.y);
    if (side == 0) return false;  // degenerate
    bool separated = true;
    for (const ImVec2& k : corners) {
      const float d = nx * (k.x - p.x) + ny * (k.y - p.y);
      if (side > 0 ? d > 0 : d < 0) {
        separated = false;
        break;
      }
    }
    if (separated) return false;
  }
  return true;
}

bool drawsTriangles(const ImDrawCmd& c) {
  return c.UserCallback == nullptr && c.ElemCount >= 3;
}

// Everything a frame draws, in drawing order, with per-command bounding boxes so that "does
// anything drawn before command (l, i) touch this box" is cheap when the answer is no.
class FrameIndex {
 public:
  explicit FrameIndex(const ImDrawData& data) : m_data(data) {
    m_boxes.resize(size_t(data.CmdListsCount));
    for (int l = 0; l < data.CmdListsCount; ++l) {
      const ImDrawList& list = *data.CmdLists[l];
      auto& boxes = m_boxes[size_t(l)];
      boxes.resize(size_t(list.CmdBuffer.Size));
      for (int i = 0; i < list.CmdBuffer.Size; ++i)
        boxes[size_t(i)] = commandBox(list, list.CmdBuffer[i]);
    }
  }
  // True when a triangle drawn before command `cmd` of list `list` shares area with `box`.
  // Commands whose ElemCount a pass set to 0 draw nothing and are skipped.
  bool drawnBefore(int list, int cmd, const Box& box) const {
    for (int l = 0; l <= list; ++l) {
      const ImDrawList& dl = *m_data.CmdLists[l];
      const int end = l == list ? cmd : dl.CmdBuffer.Size;
      for (int i = 0; i < end; ++i) {
        const ImDrawCmd& c = dl.CmdBuffer[i];
        if (!drawsTriangles(c) || !m_boxes[size_t(l)][size_t(i)].overlaps(box)) continue;
        for (unsigned t = 0; t < c.ElemCount / 3; ++t)
          if (triangleOverlaps(dl, c, t, box)) return true;
      }
    }
    return false;
  }

 private:
  static Box commandBox(const ImDrawList& l, const ImDrawCmd& c) {
    Box b{1e30f, 1e30f, -1e30f, -1e30f};
    if (!drawsTriangles(c)) return b;
    for (unsigned i = 0; i < c.ElemCount; ++i) {
      const ImVec2 p = vertex(l, c, i).pos;
      b = {std::min(b.x0, p.x), std::min(b.y0, p.y), std::max(b.x1, p.x), std::max(b.y1, p.y)};
    }
    return b.clippedTo(c.ClipRect);
  }
  const ImDrawData& m_data;
  std::vector<std::vector<Box>> m_boxes;
};

bool whole(float v) {
  return v == std::floor(v) && std::abs(v) < 1e7f;
}

// FNV-1a, 64 bits, over raw bytes.
struct Hash : td::engine::Fnv1a {
  void add(const void* p, size_t n) { bytes(p, n); }
  template <class T>
  void add(const T& v) {
    value(v);
  }
};

}  // namespace

unsigned newRenderTexture(int width, int height) {
  GLuint t = 0;
  glGenTextures(1, &t);
  glBindTexture(GL_TEXTURE_2D, t);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  return t;
}

void deleteRenderTexture(unsigned& texture) {
  if (texture) {
    GLuint g = texture;
    glDeleteTextures(1, &g);
    texture = 0;
  }
}

void addOpaqueImage(ImDrawList& dl, ImTextureID texture, ImVec2 pos, int width, int height) {
  dl.AddCallback(&opaqueImageMarker, nullptr);
  dl.AddImage(texture, pos, {pos.x + float(width), pos.y + float(height)}, {0, 0}, {1, 1});
  dl.AddCallback(ImDrawCallback_ResetRenderState, nullptr);
}

void beginClearColouredBackground(ImDrawList& dl) {
  dl.AddCallback(&backgroundBeginMarker, nullptr);
}
void endClearColouredBackground(ImDrawList& dl) {
  dl.AddCallback(&backgroundEndMarker, nullptr);
}

int dropRedundantBackgrounds(ImDrawData& data) {
  const FrameIndex index(data);
  int dropped = 0;
  for (int l = 0; l < data.CmdListsCount; ++l) {
    ImDrawList& dl = *data.CmdLists[l];
    for (int i = 0; i < dl.CmdBuffer.Size; ++i) {
      if (dl.CmdBuffer[i].UserCallback != &backgroundBeginMarker) continue;
      int end = i + 1;
      while (end < dl.CmdBuffer.Size && dl.CmdBuffer[end].UserCallback != &backgroundEndMarker)
        ++end;
      if (end == dl.CmdBuffer.Size) break;  // unmatched: leave the rest alone
      // Under every triangle of the background, the framebuffer must still hold the clear colour:
      // nothing drawn before the background (in this list or an earlier one) touches it.
      bool redundant = true;
      for (int j = i + 1; j < end && redundant; ++j) {
        const ImDrawCmd& c = dl.CmdBuffer[j];
        if (c.UserCallback) {
          redundant = false;  // a callback inside the background could change anything
          break;
        }
        for (unsigned t = 0; t < c.ElemCount / 3 && redundant; ++t) {
          const Box b = triangleBox(dl, c, t);
          if (!b.empty() && index.drawnBefore(l, i, b)) redundant = false;
        }
      }
      if (redundant) {
        for (int j = i + 1; j < end; ++j) dl.CmdBuffer[j].ElemCount = 0;
        ++dropped;
      }
      i = end;
    }
  }
  return dropped;
}

OpaqueImageCopier::~OpaqueImageCopier() {
  freeWindows();
  deleteRenderTexture(m_scratch);
  for (unsigned f : {m_readFbo, m_drawFbo, m_copyFbo})
    if (f) {
      GLuint g = f;
      glDeleteFramebuffers(1, &g);
    }
}

void OpaqueImageCopier::freeWindows() {
  for (auto& [name, w] : m_windows) deleteRenderTexture(w.texture);
  m_windows.clear();
}

void OpaqueImageCopier::cacheUnchangedWindows(bool on, const ImVec4& clearColour) {
  if (!on || clearColour.x != m_clear.x || clearColour.y != m_clear.y ||
      clearColour.z != m_clear.z || clearColour.w != m_clear.w)
    freeWindows();
  m_cacheWindows = on;
  m_clear = clearColour;
}

void OpaqueImageCopier::renderWindow(Window& w, ImDrawList* const* lists, int count, int x0, int y0,
                                     int width, int height) {
  if (!m_drawFbo) {
    GLuint f[2] = {0, 0};
    glGenFramebuffers(2, f);
    m_drawFbo = f[0];
    m_copyFbo = f[1];
  }
  if (!w.texture || w.width != width || w.height != height) {
    deleteRenderTexture(w.texture);
    w.texture = newRenderTexture(width, height);
    w.width = width;
    w.height = height;
  }
  if (!m_scratch || m_scratchWidth < width || m_scratchHeight < height) {
    deleteRenderTexture(m_scratch);
    m_scratchWidth = std::max(m_scratchWidth, width);
    m_scratchHeight = std::max(m_scratchHeight, height);
    m_scratch = newRenderTexture(m_scratchWidth, m_scratchHeight);
  }
  GLint drawFb = 0, readFb = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &drawFb);
  glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &readFb);
  // Drawn as in the window (the same backend, the same lists, the same clear colour under them)
  // into the scratch texture, whose rows run bottom-up, then copied upside down into the window's.
  glBindFramebuffer(GL_FRAMEBUFFER, m_drawFbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, m_scratch, 0);
  glDisable(GL_SCISSOR_TEST);
  glViewport(0, 0, width, height);
  glClearColor(m_clear.x, m_clear.y, m_clear.z, m_clear.w);
  glClear(GL_COLOR_BUFFER_BIT);
  ImDrawData d;
  d.Valid = true;
  d.CmdLists = const_cast<ImDrawList**>(lists);
  d.CmdListsCount = count;
  for (int i = 0; i < count; ++i) {
    d.TotalVtxCount += lists[i]->VtxBuffer.Size;
    d.TotalIdxCount += lists[i]->IdxBuffer.Size;
  }
  d.DisplayPos = {float(x0), float(y0)};
  d.DisplaySize = {float(width), float(height)};
  d.FramebufferScale = {1, 1};
  gl3RenderDrawData(&d);
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, m_copyFbo);
  glFramebufferTexture2D(GL_DRAW_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, w.texture, 0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m_drawFbo);
  glBlitFramebuffer(0, 0, width, height, 0, height, width, 0, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, GLuint(drawFb));
  glBindFramebuffer(GL_READ_FRAMEBUFFER, GLuint(readFb));
}

int OpaqueImageCopier::copyOpaqueImagesFirst(ImDrawData& data) {
  m_windowsCopied = 0;
  if (data.DisplayPos.x != 0 || data.DisplayPos.y != 0 || data.FramebufferScale.x != 1 ||
      data.FramebufferScale.y != 1)
    return 0;
  const int fbW = int(data.DisplaySize.x), fbH = int(data.DisplaySize.y);
  struct Copy {
    GLuint texture;
    int sx, sy, dx0, dy0, dx1, dy1;  // source top-left texel; destination pixels, y down
  };
  std::vector<Copy> copies;
  for (auto& [name, w] : m_windows) w.seen = false;
  const FrameIndex index(data);
  const ImTextureID font = ImGui::GetIO().Fonts->TexID;
  for (int l = 0; l < data.CmdListsCount; ++l) {
    ImDrawList& dl = *data.CmdLists[l];
    if (m_cacheWindows && dl._OwnerName && *dl._OwnerName) {
      // The window and its child windows (ImGui draws a child's list right after its parent's).
      const std::string name = dl._OwnerName, prefix = name + "/";
      int end = l + 1;
      while (end < data.CmdListsCount && data.CmdLists[end]->_OwnerName &&
             std::string(data.CmdLists[end]->_OwnerName).rfind(prefix, 0) == 0)
        ++end;
      bool cacheable = true;
      Box region{1e30f, 1e30f, -1e30f, -1e30f};
      for (int k = l; k < end && cacheable; ++k)
        for (const ImDrawCmd& c : data.CmdLists[k]->CmdBuffer) {
          if (c.UserCallback) {
            cacheable =
                c.UserCallback == &backgroundBeginMarker || c.UserCallback == &backgroundEndMarker;
          } else if (c.ElemCount > 0) {
            cacheable = c.TextureId == font;
            for (unsigned t = 0; t < c.ElemCount / 3; ++t) {
              const Box b = triangleBox(*data.CmdLists[k], c, t);
              if (b.empty()) continue;
              region = {std::min(region.x0, b.x0), std::min(region.y0, b.y0),
                        std::max(region.x1, b.x1), std::max(region.y1, b.y1)};
            }
          }
          if (!cacheable) break;
        }
      // Whole pixels around everything the window draws; nothing drawn before it there.
      const Box px = Box{std::floor(region.x0), std::floor(region.y0), std::ceil(region.x1),
                         std::ceil(region.y1)}
                         .clippedTo(ImVec4(0, 0, float(fbW), float(fbH)));
      // Copies made so far count as drawn before it: the window's texture holds the clear colour
      // wherever the window itself draws nothing.
      bool onCopy = false;
      for (const Copy& k : copies)
        onCopy = onCopy || Box{float(k.dx0), float(k.dy0), float(k.dx1), float(k.dy1)}.overlaps(px);
      if (cacheable && !px.empty() && !onCopy && !index.drawnBefore(l, 0, px)) {
        Hash h;
        h.add(px);
        h.add(m_clear);
        for (int k = l; k < end; ++k) {
          const ImDrawList& kl = *data.CmdLists[k];
          h.add(kl.VtxBuffer.Data, size_t(kl.VtxBuffer.Size) * sizeof(ImDrawVert));
          h.add(kl.IdxBuffer.Data, size_t(kl.IdxBuffer.Size) * sizeof(ImDrawIdx));
          for (const ImDrawCmd& c : kl.CmdBuffer) {
            h.add(c.ClipRect);
            h.add(c.TextureId);
            h.add(c.VtxOffset);
            h.add(c.IdxOffset);
            h.add(c.ElemCount);
            h.add(c.UserCallback);
          }
        }
        Window& w = m_windows[name];
        w.seen = true;
        if (w.previous == h.h) {  // unchanged since the last frame
          const int x0 = int(px.x0), y0 = int(px.y0), x1 = int(px.x1), y1 = int(px.y1);
          if (w.drawn != h.h || !w.texture) {
            renderWindow(w, data.CmdLists + l, end - l, x0, y0, x1 - x0, y1 - y0);
            w.drawn = h.h;
          }
          copies.push_back({GLuint(w.texture), 0, 0, x0, y0, x1, y1});
          for (int k = l; k < end; ++k)
            for (ImDrawCmd& c : data.CmdLists[k]->CmdBuffer)
              if (!c.UserCallback) c.ElemCount = 0;
          ++m_windowsCopied;
        }
        w.previous = h.h;
        l = end - 1;
        continue;
      }
    }
    for (int i = 0; i + 1 < dl.CmdBuffer.Size; ++i) {
      if (dl.CmdBuffer[i].UserCallback != &opaqueImageMarker) continue;
      ImDrawCmd& quad = dl.CmdBuffer[i + 1];
      if (quad.UserCallback || quad.ElemCount != 6) continue;
      // The quad addOpaqueImage made: its corners, uv (0,0) at the top-left and (1,1) at the
      // bottom-right, whole pixels, clipped by a whole-pixel rectangle.
      const ImDrawVert& first = vertex(dl, quad, 0);
      ImVec2 mn = first.pos, mx = first.pos;
      for (unsigned k = 1; k < 6; ++k) {
        const ImVec2 p = vertex(dl, quad, k).pos;
        mn = {std::min(mn.x, p.x), std::min(mn.y, p.y)};
        mx = {std::max(mx.x, p.x), std::max(mx.y, p.y)};
      }
      bool upright = true;
      for (unsigned k = 0; k < 6; ++k) {
        const ImDrawVert& v = vertex(dl, quad, k);
        upright = upright && v.uv.x == (v.pos.x == mx.x ? 1.0f : 0.0f) &&
                  v.uv.y == (v.pos.y == mx.y ? 1.0f : 0.0f);
      }
      const ImVec4& c = quad.ClipRect;
      if (!upright || !whole(mn.x) || !whole(mn.y) || !whole(mx.x) || !whole(mx.y) || !whole(c.x) ||
          !whole(c.y) || !whole(c.z) || !whole(c.w))
        continue;
      const Box dst =
          Box{mn.x, mn.y, mx.x, mx.y}.clippedTo(c).clippedTo(ImVec4(0, 0, float(fbW), float(fbH)));
      if (dst.empty()) {
        quad.ElemCount = 0;  // nothing of it is visible
        continue;
      }
      // Drawn first instead of here: only when nothing drawn before it touches its pixels.
      if (index.drawnBefore(l, i, dst)) continue;
      copies.push_back({GLuint(reinterpret_cast<intptr_t>(quad.TextureId)), int(dst.x0 - mn.x),
                        int(dst.y0 - mn.y), int(dst.x0), int(dst.y0), int(dst.x1), int(dst.y1)});
      quad.ElemCount = 0;
    }
  }
  for (auto it = m_windows.begin(); it != m_windows.end();)
    if (!it->second.seen) {
      deleteRenderTexture(it->second.texture);
      it = m_windows.erase(it);
    } else {
      ++it;
    }
  if (copies.empty()) return 0;
  GLint readFb = 0;
  glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &readFb);
  if (!m_readFbo) {
    GLuint f = 0;
    glGenFramebuffers(1, &f);
    m_readFbo = f;
  }
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m_readFbo);
  for (const Copy& k : copies) {
    glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, k.texture, 0);
    // Texel row r is image row r from the top; GL window y runs up, so the destination rows are
    // given top to bottom (a flip in GL terms, a straight row-for-row copy in memory).
    const int w = k.dx1 - k.dx0, h = k.dy1 - k.dy0;
    glBlitFramebuffer(k.sx, k.sy, k.sx + w, k.sy + h, k.dx0, fbH - k.dy0, k.dx1, fbH - k.dy1,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, 0, 0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, GLuint(readFb));
  return int(copies.size()) - m_windowsCopied;
}

}  // namespace td::render::imgui
