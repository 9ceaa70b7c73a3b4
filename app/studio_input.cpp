// The studio's queued keyboard input (see studio_input.hpp).
#include "app/studio_input.hpp"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <set>

namespace td::app {

namespace {
constexpr size_t kMaxQueued = 4096;  // a stuck UI must not grow the queue without bound
}

void InputQueue::pushKey(int key, bool down, int mods, bool repeat) {
  if (key < 0 || key >= int(IM_ARRAYSIZE(ImGuiIO::KeysDown))) return;
  std::lock_guard<std::mutex> lock(m_mutex);
  if (m_events.size() >= kMaxQueued) return;
  InputEvent e;
  e.type = InputEvent::Type::kKey;
  e.key = key;
  e.down = down;
  e.repeat = repeat;
  e.mods = mods;
  m_events.push_back(e);
}

void InputQueue::pushChar(unsigned codepoint) {
  std::lock_guard<std::mutex> lock(m_mutex);
  if (m_events.size() >= kMaxQueued) return;
  InputEvent e;
  e.type = InputEvent::Type::kChar;
  e.codepoint = codepoint;
  m_events.push_back(e);
}

size_t InputQueue::pending() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_events.size();
}

void InputQueue::clear() {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_events.clear();
}

std::vector<InputEvent> InputQueue::deliver(ImGuiIO& io) {
  std::lock_guard<std::mutex> lock(m_mutex);
  std::vector<InputEvent> out;
  std::set<int> changed;  // keys whose state this frame already set
  while (!m_events.empty()) {
    const InputEvent& e = m_events.front();
    if (e.type == InputEvent::Type::kKey) {
      // A repeat keeps the key down (no state change): ImGui's own repeat timer sees it held.
      if (!e.repeat && changed.count(e.key)) break;
      io.KeysDown[e.key] = e.down;
      if (!e.repeat) changed.insert(e.key);
    } else {
      if (!changed.empty()) break;  // after a key this frame: next frame, in order
      io.AddInputCharacter(e.codepoint);
    }
    out.push_back(e);
    m_events.pop_front();
  }
  // Modifiers from the keys' state, as ImGui's GLFW backend derives them.
  const auto& k = io.KeysDown;
  io.KeyCtrl = k[GLFW_KEY_LEFT_CONTROL] || k[GLFW_KEY_RIGHT_CONTROL];
  io.KeyShift = k[GLFW_KEY_LEFT_SHIFT] || k[GLFW_KEY_RIGHT_SHIFT];
  io.KeyAlt = k[GLFW_KEY_LEFT_ALT] || k[GLFW_KEY_RIGHT_ALT];
  io.KeySuper = k[GLFW_KEY_LEFT_SUPER] || k[GLFW_KEY_RIGHT_SUPER];
  return out;
}

}  // namespace td::app
