// Passes over a finished ImGui frame for a software rasteriser (see draw_passes.hpp).
#include "renderers/imgui/draw_passes.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "renderers/gl/gl_api.hpp"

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

}  // namespace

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
  if (m_readFbo) {
    GLuint f = m_readFbo;
    glDeleteFramebuffers(1, &f);
  }
}

int OpaqueImageCopier::copyOpaqueImagesFirst(ImDrawData& data) {
  if (data.DisplayPos.x != 0 || data.DisplayPos.y != 0 || data.FramebufferScale.x != 1 ||
      data.FramebufferScale.y != 1)
    return 0;
  const int fbW = int(data.DisplaySize.x), fbH = int(data.DisplaySize.y);
  struct Copy {
    GLuint texture;
    int sx, sy, dx0, dy0, dx1, dy1;  // source top-left texel; destination pixels, y down
  };
  std::vector<Copy> copies;
  const FrameIndex index(data);
  for (int l = 0; l < data.CmdListsCount; ++l) {
    ImDrawList& dl = *data.CmdLists[l];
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
  return int(copies.size());
}

}  // namespace td::render::imgui
