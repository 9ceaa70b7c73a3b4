// The studio's keyboard input: key and character events queued as they happen (GLFW's callbacks,
// or a script) and handed to ImGui frame by frame, so that a tap shorter than one frame (press and
// release between two frames, common when llvmpipe frames are slow) is never lost. ImGui 1.86 keeps
// one down/up state per key per frame: a press and its release in the same frame would cancel out,
// so each frame takes events in order until a key would change twice, or a character would follow
// a key (ImGui's text fields read a frame's characters before its keys).
#pragma once
#include <imgui.h>

#include <deque>
#include <mutex>
#include <vector>

namespace td::app {

struct InputEvent {
  enum class Type { kKey, kChar };
  Type type = Type::kKey;
  int key = 0;     // GLFW key code (the studio's io.KeysDown indices are GLFW codes)
  bool down = false;
  bool repeat = false;  // GLFW_REPEAT: a held key's auto-repeat (a press for shortcuts)
  int mods = 0;    // GLFW_MOD_* bits at the time of the event
  unsigned codepoint = 0;
};

class InputQueue {
 public:
  // Thread-safe (GLFW calls back on the main thread; scripts and tests push from it too).
  void pushKey(int key, bool down, int mods, bool repeat = false);
  void pushChar(unsigned codepoint);
  // Feeds `io` this frame's share of the queue (see the file comment) and returns the events it
  // delivered, in order: the app reads its shortcuts from them, never from polled key state.
  std::vector<InputEvent> deliver(ImGuiIO& io);
  size_t pending() const;
  void clear();

 private:
  mutable std::mutex m_mutex;
  std::deque<InputEvent> m_events;
};

}  // namespace td::app
