// The studio application: a GL context (GLFW window or OSMesa off screen), ImGui on our GL loader,
// the studio Session, the panels and the frame loop (commands of frame n applied at the start of
// n+1), exports, scripted input, screenshots, settings persistence. app/ wires the studio core
// (studio/), the panels and the renderers together.
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/settings.hpp"
#include "app/studio_input.hpp"
#include "app/studio_export.hpp"
#include "app/studio_script.hpp"
#include "panels/panel.hpp"
#include "renderers/color/png_io.hpp"
#include "studio/session.hpp"

namespace td::panels {
class FileBrowser;
}

namespace td::app {

using td::studio::CommandQueue;
using td::studio::Session;

struct StudioOptions {
  Session::Options session;
  std::string backend = "auto";  // glfw | osmesa | auto
  int width = 1600, height = 900;
  int frames = -1;               // stop after N frames (-1: until closed or the script quits)
  std::string script;            // scripted input file
  std::string screenshot;        // PNG of the last frame
  std::string dumpState;         // JSON of the session state at exit
  std::string settingsDir;       // "" : no persistence (tests)
  bool fixedDeltaTime = false;   // 1/60 s per frame (deterministic playback in tests)
  // glFinish before the frame's clock stops, so the frame time includes the GL work the driver
  // queued (benchmarks; llvmpipe otherwise rasterises part of frame n during frame n+1).
  bool finishGl = false;
};

// Where one frame's time went (milliseconds; wall clock unless named cpu), for bench_studio and
// the status bar.
struct FrameProfile {
  double total = 0;     // the whole frame() call
  double cpu = 0;       // CPU time of the UI thread during frame() (CLOCK_THREAD_CPUTIME_ID)
  double session = 0;   // Session::beginFrame (completions, intents) + texture uploads
  double build = 0;     // ImGui NewFrame .. Render: every panel's draw() and ImGui's own work
  double render = 0;    // GL clear + the draw passes + ImGui draw data (+ glFinish with finishGl)
  double present = 0;   // read-back for screenshots + buffer swap
  double waitGate = 0;  // waiting for an export frame to leave the shared ImGui/GL state
  int vertices = 0;     // ImGui vertices drawn
  int drawCalls = 0;    // ImGui draw commands (one GL draw call each)
  int imagesCopied = 0;        // opaque canvas images copied into the window, not drawn as quads
  int windowsCopied = 0;       // unchanged windows copied from their textures, not drawn
  int backgroundsSkipped = 0;  // panel backgrounds left to the clear colour
  std::vector<std::pair<std::string, double>> panels;  // each open panel's draw(), menu order
};

class StudioApp {
 public:
  explicit StudioApp(StudioOptions options);
  ~StudioApp();
  StudioApp(const StudioApp&) = delete;
  StudioApp& operator=(const StudioApp&) = delete;

  // One frame; returns false once the app should quit.
  bool frame();
  // Frames until quit or --frames; returns the exit code (1 when the script failed).
  int run();

  Session& session() { return *m_session; }
  td::panels::PanelContext& context() { return m_ctx; }
  std::vector<std::unique_ptr<td::panels::Panel>>& panels() { return m_panels; }
  // Resizes the window (GLFW) or the off-screen framebuffer (OSMesa); the layout reflows on the
  // next frame.
  void resize(int width, int height);
  // Pixels of the last rendered frame (RGB).
  td::render::Image8 lastFrame() const { return m_lastFrame; }
  void keepLastFrame(bool keep) { m_keepFrame = keep; }
  const FrameProfile& lastProfile() const { return m_profile; }
  // Commands applied at the start of the next frame (benchmarks and tests add their own).
  CommandQueue& commands() { return m_commands; }
  // Key and character events, as GLFW's callbacks queue them (tests push taps here).
  InputQueue& input() { return m_input; }
  // Tests: waits (between frames) until no export runs or waits; false on timeout.
  bool waitExports(double seconds) const { return !m_export || m_export->waitIdle(seconds); }
  // The session state, plus each open window's rectangle ("windows": {title: [x, y, w, h]}) and
  // the display size. Call between frames.
  nlohmann::json stateJson() const;
  const std::string& backendName() const { return m_backendName; }
  std::string glRenderer() const;  // GL_RENDERER of the window's context (e.g. llvmpipe)

 private:
  void handleShortcuts(const std::vector<InputEvent>& events);
  void updateCameraTexture();
  void startExport(const td::studio::ExportRequest& request);
  void saveRecipe(const td::studio::ExportRequest& request) const;
  // The figure options that draw what the screen shows now (views from `request`).
  td::render::figure::FigureOptions figureOfScreen(const td::studio::ExportRequest& request) const;
  void saveState();

  StudioOptions m_options;
  struct Gl;
  std::unique_ptr<Gl> m_gl;
  std::string m_backendName;
  mutable FrameGate m_gate;               // UI frames and export frames take turns
  std::unique_ptr<ExportThread> m_export;  // made on the first export
  std::unique_ptr<Session> m_session;
  std::vector<std::unique_ptr<td::panels::Panel>> m_panels;
  std::unique_ptr<td::panels::FileBrowser> m_browser;
  td::panels::PanelContext m_ctx;
  CommandQueue m_commands;
  InputQueue m_input;
  int m_layoutChecks = 2;  // frames after start whose windows are checked against the layout
  std::optional<ScriptDriver> m_script;
  std::vector<std::string> m_shots;
  td::render::Image8 m_lastFrame;
  bool m_keepFrame = false, m_quit = false;
  int m_frameCount = 0;
  double m_lastFrameMs = 0;
  FrameProfile m_profile;
  std::string m_scriptError;
  StudioSettings m_settings;
};

}  // namespace td::app
