// Scripted input for the studio (tests, screenshots, benchmarks): clicks, drags, hovers and keys
// addressed by widget id path ("Scene browser/scene3", see panels/probe.hpp), injected into ImGui's
// IO before each frame, plus settle / wait / screenshot / quit.
//
// One command per line ('#' starts a comment):
//   key NAME        press and release (Left Right Up Down Home End Space Escape F1; ctrl+q)
//   taps NAME...    press and release each key in turn, all queued at once (taps shorter than a
//                   frame, as a fast typist's between two slow frames)
//   char C          type one character (e.g. "char ?")
//   type TEXT       queue the characters of TEXT at once
//   click ID        move over the widget, press, release
//   drag F ID       press inside the widget, move to fraction F (0..1) of its width, release
//   hover ID        move the mouse over the widget's centre
//   wait N          let N frames pass
//   settle [S]      wait until the queued keys are delivered, then (up to S s, default 60) until
//                   the worker is idle, then 3 frames
//   screenshot FILE write the next rendered frame as PNG
//   touch FILE      create FILE (a handshake for an outside driver such as xdotool)
//   wait-file FILE [S]  block frames until FILE exists (S s, default 60)
//   quit            leave the app (exit code 0)
#pragma once
#include <imgui.h>

#include <functional>
#include <string>
#include <vector>

namespace td::app {

struct ScriptCommand {
  std::string op, arg;
  double value = 0;
  int line = 0;
};

class ScriptDriver {
 public:
  // Throws InputError(file, "line N: ...") on an unknown command or a missing argument.
  static ScriptDriver parse(const std::string& text, const std::string& file);

  struct Hooks {
    std::function<bool(double seconds)> settle;
    std::function<void(const std::string& path)> screenshot;  // of the frame about to be drawn
    std::function<void()> quit;
    // Keyboard input goes through the app's input queue (app/studio_input.hpp), as GLFW's
    // callbacks do: a script's taps arrive like a user's.
    std::function<void(int key, bool down, int mods)> key;
    std::function<void(unsigned codepoint)> character;
    std::function<size_t()> pendingInput;  // events queued but not yet handed to the UI
  };
  // Before ImGui::NewFrame (after the platform backend's NewFrame): injects this frame's input.
  // Throws Error naming the script line when a widget id is unknown.
  void beforeFrame(ImGuiIO& io, const Hooks& hooks);
  bool finished() const { return m_pc >= m_cmds.size(); }
  const std::vector<ScriptCommand>& commands() const { return m_cmds; }

 private:
  std::string m_file;
  std::vector<ScriptCommand> m_cmds;
  size_t m_pc = 0;
  int m_phase = 0, m_wait = 0;
  double m_waitStart = 0;
};

// GLFW key code of a key name (the studio's KeysDown indices are GLFW codes on both backends);
// -1 if unknown.
int keyCode(const std::string& name);
// Sets io.KeyMap to GLFW codes (the OSMesa backend has no GLFW to do it).
void setGlfwKeyMap(ImGuiIO& io);

}  // namespace td::app
