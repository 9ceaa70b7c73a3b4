// Canvas render cache: a panel's custom-drawn content rendered once into a GL texture (a
// framebuffer object) per distinct input, then drawn as one textured quad while the inputs stay the
// same. On Mesa's llvmpipe (OSMesa, and Xvfb + GLFW) the GL cost of a frame grows with the number
// of ImGui primitives (about 1 ms per thousand vertices on the 2-core box: docs/results.md,
// Studio), and a BEV with LiDAR, rings, waypoints and legend is thousands of them; scrubbing the
// denoising steps revisits the same (scene, step) views, so each is drawn once and then reused.
#pragma once
#include <imgui.h>

#include <cstdint>
#include <functional>
#include <list>
#include <string>
#include <unordered_map>

#include "renderers/views/view_common.hpp"

namespace td::panels {

class RenderCache {
 public:
  // `capacity` textures and `maxBytes` of RGBA texels at most (least recently used ones go
  // first): a 4K window must not turn 24 BEV textures into 400 MB.
  explicit RenderCache(size_t capacity = 24, size_t maxBytes = size_t(64) << 20);
  ~RenderCache();  // needs the GL context that created the textures to be current
  RenderCache(const RenderCache&) = delete;
  RenderCache& operator=(const RenderCache&) = delete;

  // Puts the content for `key` into `dl` at `r`: from the texture when `key` (plus r's pixel size)
  // was drawn before, else `draw` renders it into a new texture first. `draw` gets a rectangle at
  // the origin of r's size and must paint every pixel opaquely (views start with their background),
  // so the texture equals what drawing straight into `dl` would show. Outside an ImGui frame, or
  // with the cache disabled, `draw` draws straight into `dl`.
  void draw(ImDrawList& dl, const td::render::Rect& r, const std::string& key,
            const std::function<void(ImDrawList&, const td::render::Rect&)>& draw);
  void clear();
  size_t hits() const { return m_hits; }
  size_t misses() const { return m_misses; }
  size_t size() const { return m_entries.size(); }
  size_t bytes() const { return m_bytes; }

  // Off: every call draws straight into the panel (TD_STUDIO_NO_RENDER_CACHE=1, or tests that
  // compare both paths).
  static void setEnabled(bool on);
  static bool enabled();

 private:
  struct Entry {
    unsigned texture = 0;
    int width = 0, height = 0;
    std::list<std::string>::iterator lru;
  };
  bool renderInto(Entry& e, int w, int h, float rw, float rh,
                  const std::function<void(ImDrawList&, const td::render::Rect&)>& draw);

  void evictOldest();

  size_t m_capacity, m_maxBytes, m_bytes = 0;
  std::unordered_map<std::string, Entry> m_entries;
  std::list<std::string> m_lru;  // front: most recently used
  unsigned m_fbo = 0, m_copyFbo = 0;
  unsigned m_scratch = 0;  // what renderInto draws into before the upside-down copy
  int m_scratchWidth = 0, m_scratchHeight = 0;
  size_t m_hits = 0, m_misses = 0;
};

// A key part for floats (exact bits, so any change of zoom or pan misses).
std::string keyOf(float v);
std::string keyOf(const void* p);

}  // namespace td::panels
