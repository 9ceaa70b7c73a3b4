// Scripted input for the studio (see studio_script.hpp).
#include "app/studio_script.hpp"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/core/error.hpp"
#include "panels/probe.hpp"

namespace td::app {

using td::engine::Error;
using td::engine::InputError;

int keyCode(const std::string& n) {
  static const std::pair<const char*, int> kKeys[] = {
      {"Left", GLFW_KEY_LEFT},   {"Right", GLFW_KEY_RIGHT}, {"Up", GLFW_KEY_UP},
      {"Down", GLFW_KEY_DOWN},   {"Home", GLFW_KEY_HOME},   {"End", GLFW_KEY_END},
      {"Space", GLFW_KEY_SPACE}, {"Escape", GLFW_KEY_ESCAPE}, {"F1", GLFW_KEY_F1},
      {"Enter", GLFW_KEY_ENTER}, {"Tab", GLFW_KEY_TAB},     {"Backspace", GLFW_KEY_BACKSPACE},
      {"q", GLFW_KEY_Q}};
  for (const auto& [name, code] : kKeys)
    if (n == name) return code;
  return -1;
}

void setGlfwKeyMap(ImGuiIO& io) {
  io.KeyMap[ImGuiKey_Tab] = GLFW_KEY_TAB;
  io.KeyMap[ImGuiKey_LeftArrow] = GLFW_KEY_LEFT;
  io.KeyMap[ImGuiKey_RightArrow] = GLFW_KEY_RIGHT;
  io.KeyMap[ImGuiKey_UpArrow] = GLFW_KEY_UP;
  io.KeyMap[ImGuiKey_DownArrow] = GLFW_KEY_DOWN;
  io.KeyMap[ImGuiKey_PageUp] = GLFW_KEY_PAGE_UP;
  io.KeyMap[ImGuiKey_PageDown] = GLFW_KEY_PAGE_DOWN;
  io.KeyMap[ImGuiKey_Home] = GLFW_KEY_HOME;
  io.KeyMap[ImGuiKey_End] = GLFW_KEY_END;
  io.KeyMap[ImGuiKey_Insert] = GLFW_KEY_INSERT;
  io.KeyMap[ImGuiKey_Delete] = GLFW_KEY_DELETE;
  io.KeyMap[ImGuiKey_Backspace] = GLFW_KEY_BACKSPACE;
  io.KeyMap[ImGuiKey_Space] = GLFW_KEY_SPACE;
  io.KeyMap[ImGuiKey_Enter] = GLFW_KEY_ENTER;
  io.KeyMap[ImGuiKey_Escape] = GLFW_KEY_ESCAPE;
  io.KeyMap[ImGuiKey_A] = GLFW_KEY_A;
  io.KeyMap[ImGuiKey_C] = GLFW_KEY_C;
  io.KeyMap[ImGuiKey_V] = GLFW_KEY_V;
  io.KeyMap[ImGuiKey_X] = GLFW_KEY_X;
  io.KeyMap[ImGuiKey_Y] = GLFW_KEY_Y;
  io.KeyMap[ImGuiKey_Z] = GLFW_KEY_Z;
}

ScriptDriver ScriptDriver::parse(const std::string& text, const std::string& file) {
  ScriptDriver d;
  d.m_file = file;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (const auto hash = line.find('#'); hash != std::string::npos && line.rfind("char", 0) != 0)
      line = line.substr(0, hash);
    std::istringstream ls(line);
    ScriptCommand c;
    c.line = n;
    if (!(ls >> c.op)) continue;
    std::string rest;
    std::getline(ls, rest);
    const auto b = rest.find_first_not_of(" \t");
    rest = b == std::string::npos ? "" : rest.substr(b, rest.find_last_not_of(" \t\r") - b + 1);
    auto bad = [&](const std::string& why) {
      return InputError(file, "line " + std::to_string(n) + ": " + why);
    };
    if (c.op == "key") {
      std::string k = rest;
      if (k.rfind("ctrl+", 0) == 0) k = k.substr(5), c.value = 1;
      if (keyCode(k) < 0) throw bad("unknown key '" + rest + "'");
      c.arg = k;
    } else if (c.op == "taps") {
      std::istringstream ks(rest);
      std::string k;
      int count = 0;
      while (ks >> k) {
        if (keyCode(k) < 0) throw bad("unknown key '" + k + "'");
        ++count;
      }
      if (count == 0) throw bad("taps needs key names");
      c.arg = rest;
    } else if (c.op == "char") {
      if (rest.size() != 1) throw bad("char takes one character");
      c.arg = rest;
    } else if (c.op == "type") {
      if (rest.empty()) throw bad("type needs text");
      c.arg = rest;
    } else if (c.op == "click" || c.op == "hover" || c.op == "screenshot" || c.op == "touch") {
      if (rest.empty()) throw bad(c.op + " needs an argument");
      c.arg = rest;
    } else if (c.op == "drag") {
      std::istringstream rs(rest);
      if (!(rs >> c.value) || c.value < 0 || c.value > 1) throw bad("drag needs a fraction 0..1");
      std::getline(rs, c.arg);
      c.arg = c.arg.substr(c.arg.find_first_not_of(" \t") == std::string::npos
                               ? c.arg.size()
                               : c.arg.find_first_not_of(" \t"));
      if (c.arg.empty()) throw bad("drag needs a widget id");
    } else if (c.op == "wait") {
      try {
        c.value = std::stoi(rest);
      } catch (const std::exception&) {
        throw bad("wait needs a frame count");
      }
    } else if (c.op == "settle") {
      c.value = rest.empty() ? 60.0 : std::atof(rest.c_str());
    } else if (c.op == "wait-file") {
      std::istringstream rs(rest);
      rs >> c.arg;
      if (c.arg.empty()) throw bad("wait-file needs a path");
      if (!(rs >> c.value)) c.value = 60.0;
    } else if (c.op == "quit") {
    } else {
      throw bad("unknown command '" + c.op + "'");
    }
    d.m_cmds.push_back(c);
  }
  return d;
}

namespace {
double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void ScriptDriver::beforeFrame(ImGuiIO& io, const Hooks& hooks) {
  // Several instantaneous commands may run in one frame; input commands take frames.
  for (int guard = 0; guard < 1000 && m_pc < m_cmds.size(); ++guard) {
    const ScriptCommand& c = m_cmds[m_pc];
    auto next = [&] {
      ++m_pc;
      m_phase = 0;
    };
    auto rectOf = [&](const std::string& id) {
      const auto& p = td::panels::probes();
      auto it = p.find(id);
      if (it == p.end()) {
        std::string known;
        for (const auto& [k, r] : p) known += (known.empty() ? "" : ", ") + k;
        throw Error(m_file + ": line " + std::to_string(c.line) + ": no widget '" + id +
                    "' on screen (known: " + known + ")");
      }
      return it->second;
    };
    if (c.op == "wait") {
      if (m_phase == 0) m_wait = int(c.value), m_phase = 1;
      if (m_wait-- > 0) return;
      next();
    } else if (c.op == "settle") {
      // Keys still queued would act after the settle: let them reach the UI (one frame each).
      if (m_phase == 0 && hooks.pendingInput && hooks.pendingInput() > 0) return;
      if (m_phase == 0) {
        if (hooks.settle && !hooks.settle(c.value))
          throw Error(m_file + ": line " + std::to_string(c.line) + ": worker still busy after " +
                      std::to_string(c.value) + " s");
        m_phase = 1, m_wait = 3;
      }
      if (m_wait-- > 0) return;
      next();
    } else if (c.op == "screenshot") {
      if (hooks.screenshot) hooks.screenshot(c.arg);
      next();
      return;  // the shot is of this frame
    } else if (c.op == "touch") {
      std::ofstream(c.arg) << "ready\n";
      next();
    } else if (c.op == "wait-file") {
      if (m_phase == 0) m_waitStart = nowSeconds(), m_phase = 1;
      if (!std::filesystem::exists(c.arg)) {
        if (nowSeconds() - m_waitStart > c.value)
          throw Error(m_file + ": line " + std::to_string(c.line) + ": '" + c.arg +
                      "' did not appear");
        return;
      }
      next();
    } else if (c.op == "quit") {
      if (hooks.quit) hooks.quit();
      next();
      return;
    } else if (c.op == "key") {
      // Queued like GLFW's callbacks queue a tap: the app delivers press and release in turn.
      const int k = keyCode(c.arg);
      const bool ctrl = c.value > 0;
      if (!hooks.key) throw Error(m_file + ": line " + std::to_string(c.line) + ": no keyboard");
      if (ctrl) hooks.key(GLFW_KEY_LEFT_CONTROL, true, GLFW_MOD_CONTROL);
      hooks.key(k, true, ctrl ? GLFW_MOD_CONTROL : 0);
      hooks.key(k, false, ctrl ? GLFW_MOD_CONTROL : 0);
      if (ctrl) hooks.key(GLFW_KEY_LEFT_CONTROL, false, 0);
      next();
      return;
    } else if (c.op == "taps") {
      if (!hooks.key) throw Error(m_file + ": line " + std::to_string(c.line) + ": no keyboard");
      std::istringstream ks(c.arg);
      std::string name;
      while (ks >> name) {
        hooks.key(keyCode(name), true, 0);
        hooks.key(keyCode(name), false, 0);
      }
      next();
      return;
    } else if (c.op == "char" || c.op == "type") {
      if (!hooks.character)
        throw Error(m_file + ": line " + std::to_string(c.line) + ": no keyboard");
      for (char ch : c.arg) hooks.character(static_cast<unsigned char>(ch));
      next();
      return;
    } else if (c.op == "hover") {
      io.MousePos = rectOf(c.arg).centre();
      next();
      return;
    } else if (c.op == "click") {
      if (m_phase == 0) {
        io.MousePos = rectOf(c.arg).centre();
        m_phase = 1;
        return;
      }
      if (m_phase == 1) {
        io.MouseDown[0] = true;
        m_phase = 2;
        return;
      }
      io.MouseDown[0] = false;
      next();
      return;
    } else if (c.op == "drag") {
      const auto r = rectOf(c.arg);
      const ImVec2 target{r.x + float(c.value) * r.w, r.y + 0.5f * r.h};
      if (m_phase == 0) {
        io.MousePos = target;
        m_phase = 1;
        return;
      }
      if (m_phase == 1) {
        io.MouseDown[0] = true;
        m_phase = 2;
        return;
      }
      if (m_phase == 2) {
        io.MousePos = target;
        m_phase = 3;
        return;
      }
      io.MouseDown[0] = false;
      next();
      return;
    }
  }
}

}  // namespace td::app
