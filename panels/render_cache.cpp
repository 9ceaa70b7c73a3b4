// Canvas render cache (see render_cache.hpp): framebuffer-object textures keyed by the panel's
// inputs, least recently used reused first.
#include "panels/render_cache.hpp"

#include "panels/canvas.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "renderers/gl/gl_api.hpp"
#include "renderers/imgui/draw_passes.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::panels {

namespace R = td::render;

namespace {
bool initialEnabled() {
  const char* e = std::getenv("TD_STUDIO_NO_RENDER_CACHE");
  return !(e && *e && std::strcmp(e, "0") != 0);
}
bool g_enabled = initialEnabled();
}  // namespace

void RenderCache::setEnabled(bool on) {
  g_enabled = on;
}
bool RenderCache::enabled() {
  return g_enabled;
}

std::string keyOf(float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return std::to_string(bits);
}
std::string keyOf(const void* p) {
  return std::to_string(reinterpret_cast<uintptr_t>(p));
}

RenderCache::RenderCache(size_t capacity, size_t maxBytes)
    : m_capacity(std::max<size_t>(1, capacity)), m_maxBytes(maxBytes) {}

void RenderCache::evictOldest() {
  auto old = m_entries.find(m_lru.back());
  R::imgui::deleteRenderTexture(old->second.texture);
  m_bytes -= size_t(old->second.width) * old->second.height * 4;
  m_entries.erase(old);
  m_lru.pop_back();
}

RenderCache::~RenderCache() {
  clear();
  R::imgui::deleteRenderTexture(m_scratch);
  for (unsigned f : {m_fbo, m_copyFbo})
    if (f) {
      GLuint g = f;
      glDeleteFramebuffers(1, &g);
    }
}

void RenderCache::clear() {
  for (auto& [key, e] : m_entries) R::imgui::deleteRenderTexture(e.texture);
  m_entries.clear();
  m_lru.clear();
  m_bytes = 0;
}

bool RenderCache::renderInto(Entry& e, int w, int h, float rw, float rh,
                             const std::function<void(ImDrawList&, const R::Rect&)>& draw) {
  if (!m_fbo) {
    GLuint f[2] = {0, 0};
    glGenFramebuffers(2, f);
    m_fbo = f[0];
    m_copyFbo = f[1];
  }
  if (!e.texture || e.width != w || e.height != h) {
    R::imgui::deleteRenderTexture(e.texture);
    e.texture = R::imgui::newRenderTexture(w, h);
    e.width = w;
    e.height = h;
  }
  // Drawn into a scratch texture first (GL's rows run bottom-up there), then copied upside down
  // into the entry's texture, whose rows then run top-down like the window framebuffer's memory:
  // the frame can copy it into the window row for row (renderers/imgui/draw_passes.hpp).
  if (!m_scratch || m_scratchWidth < w || m_scratchHeight < h) {
    R::imgui::deleteRenderTexture(m_scratch);
    m_scratchWidth = std::max(w, m_scratchWidth);
    m_scratchHeight = std::max(h, m_scratchHeight);
    m_scratch = R::imgui::newRenderTexture(m_scratchWidth, m_scratchHeight);
  }
  GLint previous = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &previous);
  glBindFramebuffer(GL_FRAMEBUFFER, m_copyFbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, e.texture, 0);
  const bool copyOk = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  glBindFramebuffer(GL_FRAMEBUFFER, m_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, m_scratch, 0);
  if (!copyOk || glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    glBindFramebuffer(GL_FRAMEBUFFER, GLuint(previous));
    return false;
  }
  glDisable(GL_SCISSOR_TEST);
  glViewport(0, 0, w, h);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  // A draw list of its own on the frame's shared data (font, white pixel), drawn by the same ImGui
  // GL3 backend as the window, into the framebuffer object instead of the screen.
  ImDrawList list(ImGui::GetDrawListSharedData());
  list._ResetForNewFrame();
  list.PushTextureID(ImGui::GetIO().Fonts->TexID);
  list.PushClipRect({0, 0}, {float(w), float(h)});
  draw(list, R::Rect{0, 0, rw, rh});  // the exact size: layouts inside depend on it
  list.PopClipRect();
  ImDrawList* lists[1] = {&list};
  ImDrawData data;
  data.Valid = true;
  data.CmdLists = lists;
  data.CmdListsCount = 1;
  data.TotalVtxCount = list.VtxBuffer.Size;
  data.TotalIdxCount = list.IdxBuffer.Size;
  data.DisplayPos = {0, 0};
  data.DisplaySize = {float(w), float(h)};
  data.FramebufferScale = {1, 1};
  td::render::imgui::gl3RenderDrawData(&data);
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, m_copyFbo);
  glBlitFramebuffer(0, 0, w, h, 0, h, w, 0, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, GLuint(previous));
  return true;
}

void RenderCache::draw(ImDrawList& dl, const R::Rect& r, const std::string& key,
                       const std::function<void(ImDrawList&, const R::Rect&)>& draw) {
  const int w = int(std::ceil(r.w)), h = int(std::ceil(r.h));
  if (!g_enabled || ImGui::GetCurrentContext() == nullptr || w <= 0 || h <= 0 || w > 8192 ||
      h > 8192) {
    draw(dl, r);
    markOpaque(r);
    return;
  }
  const std::string full = key + "|" + keyOf(r.w) + "x" + keyOf(r.h);
  auto it = m_entries.find(full);
  if (it != m_entries.end()) {
    ++m_hits;
    m_lru.splice(m_lru.begin(), m_lru, it->second.lru);
  } else {
    ++m_misses;
    const size_t need = size_t(w) * h * 4;
    while (!m_lru.empty() && (m_entries.size() >= m_capacity || m_bytes + need > m_maxBytes))
      evictOldest();
    Entry e;
    m_lru.push_front(full);
    e.lru = m_lru.begin();
    it = m_entries.emplace(full, e).first;
    // The content is drawn at the origin, so the texture does not depend on where the window is.
    m_bytes += need;
    if (!renderInto(it->second, w, h, r.w, r.h, draw)) {
      m_bytes -= need;
      m_lru.erase(it->second.lru);
      if (it->second.texture) {
        GLuint t = it->second.texture;
        glDeleteTextures(1, &t);
      }
      m_entries.erase(it);
      draw(dl, r);
      markOpaque(r);
      return;
    }
  }
  const auto tex = reinterpret_cast<ImTextureID>(static_cast<intptr_t>(it->second.texture));
  // Opaque: drawn without blending, or copied into the window before the frame is drawn.
  dl.PushClipRect(r.min(), r.max(), true);
  td::render::imgui::addOpaqueImage(dl, tex, r.min(), w, h);
  dl.PopClipRect();
  markOpaque(r);
}

}  // namespace td::panels
