// The studio application and frame loop (see studio_app.hpp).
#include "app/studio_app.hpp"

#define GLFW_INCLUDE_NONE
#include <deque>
#include <mutex>
#include <optional>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <imgui_internal.h>

#include <chrono>
#include <ctime>
#include <filesystem>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "panels/file_browser.hpp"
#include "panels/layout.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "renderers/figure/figure.hpp"
#include "renderers/figure/figure_render.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/imgui/draw_passes.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::app {

namespace R = td::render;
namespace fig = td::render::figure;
namespace cmd = td::studio::cmd;
using td::engine::Error;
using td::studio::ExportRequest;

struct StudioApp::Gl {
  std::unique_ptr<R::gl::GlContext> context;
  ImGuiContext* imgui = nullptr;
  bool glfwBackend = false;
  std::unique_ptr<R::imgui::GlTexture> camera;
  const fig::SceneVisual* cameraScene = nullptr;
  std::unique_ptr<R::imgui::OpaqueImageCopier> copier;
};

namespace {
// GLFW's key and character callbacks queue every event (app/studio_input.hpp); ImGui's own key and
// char callbacks are replaced by these (its mouse, scroll and focus callbacks stay).
InputQueue* g_input = nullptr;
void onKey(GLFWwindow*, int key, int, int action, int mods) {
  if (g_input) g_input->pushKey(key, action != GLFW_RELEASE, mods, action == GLFW_REPEAT);
}
void onChar(GLFWwindow*, unsigned c) {
  if (g_input) g_input->pushChar(c);
}

using Clock = std::chrono::steady_clock;
double msBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}
}  // namespace

StudioApp::StudioApp(StudioOptions o) : m_options(std::move(o)), m_gl(std::make_unique<Gl>()) {
  if (!m_options.settingsDir.empty()) {
    try {
      m_settings = loadSettings(m_options.settingsDir);
    } catch (const std::exception& e) {
      TD_WARN("studio: " << e.what() << " (using defaults)");
    }
  }
  R::gl::ContextOptions co;
  co.width = m_options.width;
  co.height = m_options.height;
  co.title = "TrajDiff Studio";
  co.vsync = false;
  m_gl->context = R::gl::makeContext(m_options.backend, co);
  m_gl->context->makeCurrent();
  m_backendName = m_gl->context->kindName();
  IMGUI_CHECKVERSION();
  m_gl->imgui = ImGui::CreateContext();
  ImGui::SetCurrentContext(m_gl->imgui);
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // layout written by us, atomically (settings.cpp)
  io.LogFilename = nullptr;
  io.Fonts->AddFontDefault();
  if (!m_options.settingsDir.empty()) loadImGuiLayout(m_options.settingsDir);
  m_gl->glfwBackend = m_gl->context->kind() == R::gl::ContextKind::kGlfw;
  if (m_gl->glfwBackend) {
    auto* win = static_cast<GLFWwindow*>(m_gl->context->nativeWindow());
    ImGui_ImplGlfw_InitForOpenGL(win, true);
    g_input = &m_input;
    glfwSetKeyCallback(win, onKey);  // replaces ImGui's, which would set key state directly
    glfwSetCharCallback(win, onChar);
  } else {
    setGlfwKeyMap(io);
  }
  if (!R::imgui::gl3Init("#version 330 core"))
    throw Error("ImGui OpenGL3 backend failed to initialise");
  ImGui::StyleColorsDark();
  // The studio's text is ImGui's default font at its own size: sampled nearest, the same pixels.
  if (!R::imgui::gl3UseNearestFontSampling()) throw Error("ImGui OpenGL3 backend: no font texture");
  // An opaque window background: the dark style's (0.06, 0.06, 0.06, 0.94) over the old clear
  // colour (0.09, 0.09, 0.11), which the frame now clears to, so that a panel window with nothing
  // beneath it may leave its background to the clear (renderers/imgui/draw_passes.hpp).
  ImVec4& windowBg = ImGui::GetStyle().Colors[ImGuiCol_WindowBg];
  windowBg = {windowBg.x * windowBg.w + 0.09f * (1 - windowBg.w),
              windowBg.y * windowBg.w + 0.09f * (1 - windowBg.w),
              windowBg.z * windowBg.w + 0.11f * (1 - windowBg.w), 1.0f};
  m_gl->copier = std::make_unique<R::imgui::OpaqueImageCopier>();

  Session::Options so = m_options.session;
  so.recent = m_settings.recent;
  try {
    so.view.coloring = R::parseSampleColoring(m_settings.colorBy);
  } catch (const std::exception&) {
    TD_WARN("studio: settings colour '" << m_settings.colorBy << "' is not sample, step or score");
  }
  m_session = std::make_unique<Session>(so);
  m_panels = td::panels::makePanels();
  m_browser = std::make_unique<td::panels::FileBrowser>();
  for (auto& p : m_panels)
    if (auto it = m_settings.panelsOpen.find(p->name()); it != m_settings.panelsOpen.end())
      p->open = it->second;
  if (!m_options.script.empty())
    m_script = ScriptDriver::parse(td::engine::readFile(m_options.script), m_options.script);
}

StudioApp::~StudioApp() {
  try {
    saveState();
  } catch (const std::exception& e) {
    TD_WARN("studio: settings not saved: " << e.what());
  }
  m_export.reset();   // cancels a running export (its temp file is removed), joins the thread
  m_session.reset();  // stops the worker before GL goes away
  m_gl->context->makeCurrent();
  ImGui::SetCurrentContext(m_gl->imgui);
  m_gl->camera.reset();
  m_gl->copier.reset();
  ImGui::SetCurrentContext(m_gl->imgui);
  m_panels.clear();  // their render caches hold GL textures of this context
  R::imgui::gl3Shutdown();
  if (m_gl->glfwBackend) ImGui_ImplGlfw_Shutdown();
  if (g_input == &m_input) g_input = nullptr;
  ImGui::DestroyContext(m_gl->imgui);
}

std::string StudioApp::glRenderer() const {
  std::lock_guard<FrameGate> hold(m_gate);  // GL's function table is shared with the export thread
  m_gl->context->makeCurrent();
  return m_gl->context->glRenderer();
}

void StudioApp::saveState() {
  if (!m_options.dumpState.empty())
    td::engine::writeFileAtomic(m_options.dumpState, stateJson().dump(2) + "\n");
  if (m_options.settingsDir.empty()) return;
  StudioSettings s = m_settings;
  s.dataDir = m_session->dataDir();
  s.checkpoints.clear();
  for (const auto& m : m_session->models()) s.checkpoints.push_back(m.source);
  s.params = m_session->defaults().logged();  // what-if inputs are never persisted
  for (const auto& p : m_panels) s.panelsOpen[p->name()] = p->open;
  s.windowWidth = m_gl->context->width();
  s.windowHeight = m_gl->context->height();
  const char* colorings[] = {"sample", "step", "score"};
  s.colorBy = colorings[int(m_session->view().coloring)];
  s.recent = m_session->recent();
  ImGui::SetCurrentContext(m_gl->imgui);
  saveImGuiLayout(m_options.settingsDir);
  saveSettings(m_options.settingsDir, s);
}

nlohmann::json StudioApp::stateJson() const {
  const Session& s = *m_session;
  nlohmann::json j;
  j["backend"] = m_backendName;
  j["frames"] = m_frameCount;
  j["scene_index"] = s.sceneIndex();
  j["token"] = s.currentRow() ? s.currentRow()->token : "";
  j["scenes"] = s.scenes().size();
  j["step"] = s.step();
  j["num_steps"] = s.numSteps();
  j["playing"] = s.playing();
  j["highlight"] = s.highlightedSample();
  j["help"] = s.helpVisible();
  j["k"] = s.params().k;
  j["seed"] = s.params().seed;
  j["steps"] = s.params().steps;
  j["eta"] = s.params().eta;
  j["noise_scale"] = s.params().noiseScale;
  j["precision"] = s.params().precision;
  j["command"] = s.params().command;
  j["speed"] = s.params().speed;
  j["default_command"] = s.defaults().command;
  j["whatif_edits"] = s.whatIfEdits();
  j["whatif_scene_only"] = s.whatIfScopedToScene();
  j["waiting_for"] = s.waitingFor();
  j["coloring"] = int(s.view().coloring);
  j["bev_camera"] = {s.view().bev.centreX, s.view().bev.centreY, s.view().bev.span};
  j["errors"] = s.errors();
  j["cached_plans"] = s.cachedPlans();
  j["eval_done"] = s.evalDone();
  j["script_error"] = m_scriptError;
  j["visible_order"] = s.visibleOrder();
  nlohmann::json models = nlohmann::json::array();
  for (int m = 0; m < int(s.models().size()); ++m) {
    const auto& slot = s.models()[size_t(m)];
    nlohmann::json mj{{"name", slot.name}, {"error", slot.error}, {"usable", slot.usable()}};
    if (const auto* p = s.plan(m); p && p->run) {
      mj["k"] = p->run->plan.k;
      mj["chosen"] = p->run->plan.chosen;
      mj["edited"] = s.edit(m).has_value();
      if (p->scores) mj["scored_samples"] = p->scores->samples.size();
    }
    models.push_back(mj);
  }
  j["models"] = models;
  {
    // ImGui's windows as last laid out (the context is shared with the export thread: gated).
    std::lock_guard<FrameGate> hold(m_gate);
    ImGui::SetCurrentContext(m_gl->imgui);
    nlohmann::json w = nlohmann::json::object();
    for (const auto& p : m_panels)
      if (const ImGuiWindow* win = ImGui::FindWindowByName(p->name()); win && p->open && win->Active)
        w[p->name()] = {win->Pos.x, win->Pos.y, win->Size.x, win->Size.y};
    j["windows"] = w;
    j["display"] = {ImGui::GetIO().DisplaySize.x, ImGui::GetIO().DisplaySize.y};
    j["menu_bar_height"] = td::panels::menuBarHeight();
    j["status_bar_height"] = td::panels::statusBarHeight();
  }
  return j;
}

fig::FigureOptions StudioApp::figureOfScreen(const ExportRequest& r) const {
  const Session& s = *m_session;
  fig::FigureOptions fo;
  fo.views = r.views.empty() ? std::vector<std::string>{"bev"} : r.views;
  fo.width = r.width > 0 ? r.width : m_gl->context->width();
  fo.height = r.height > 0 ? r.height : m_gl->context->height();
  fo.step = s.step() >= s.numSteps() ? -1 : s.step();
  const auto& v = s.view();
  fo.bev = v.bev;
  fo.annotations = v.annotations;
  fo.coloring = v.coloring;
  fo.attention = v.attention;
  fo.showX0 = v.showX0;
  fo.style = m_ctx.style;
  if (const int m = s.firstPlanModel(); m >= 0) {
    // What the panels show: score colouring only where the samples were scored, the attention map
    // of the step on screen.
    const auto& run = *s.plan(m)->run;
    fo.coloring = fig::effectiveColoring(run, s.step(), v.coloring);
    fo.attention = fig::attentionAtStep(v.attention, run, s.step());
  }
  return fo;
}

void StudioApp::startExport(const ExportRequest& r) {
  const Session& s = *m_session;
  if (!s.scene()) throw Error("export: no scene loaded");
  if (r.kind == ExportRequest::Kind::kRecipe) return saveRecipe(r);
  ExportTask t;
  t.path = r.path;
  t.video = r.kind == ExportRequest::Kind::kVideo;
  t.fps = r.fps;
  t.scene = s.scene();
  for (int m = 0; m < int(s.models().size()); ++m)
    if (const auto* p = s.plan(m); p && p->run) t.runs.push_back(p->run);
  if (t.runs.empty()) throw Error("export: no plan to export yet");
  t.options = figureOfScreen(r);
  fig::expandViews(t.options.views);  // an unknown view fails here, on the UI thread
  if (!m_export) m_export = std::make_unique<ExportThread>(m_gate);
  m_export->start(std::move(t));
}

void StudioApp::saveRecipe(const ExportRequest& req) const {
  const Session& s = *m_session;
  const auto* row = s.currentRow();
  if (!row) throw Error("save recipe: no scene selected");
  fig::Recipe r;
  r.data = s.dataDir();
  r.tokens = {row->token};
  for (const auto& m : s.models()) {
    if (!m.usable()) continue;
    const std::string cfg = td::studio::randomInitConfig(m.source);
    if (!cfg.empty())
      r.randomInit = cfg;
    else
      r.checkpoints.push_back(m.source);
  }
  if (!r.randomInit.empty() && !r.checkpoints.empty())
    throw Error("save recipe: a recipe holds either checkpoints or one random-init model");
  if (!s.whatIfEdits().empty() && (s.params().command >= 0 || s.params().speed >= 0))
    throw Error("save recipe: recipes replan from the log's inputs; reset the what-if command / "
                "speed first (the PNG and MP4 exports keep them)");
  r.initSeed = m_options.session.initSeed;
  r.figure = figureOfScreen(req);
  fig::expandViews(r.figure.views);
  r.k = s.params().k;
  r.steps = s.params().steps;
  r.eta = s.params().eta;
  r.noiseScale = s.params().noiseScale;
  r.seed = s.params().seed;
  r.out = std::filesystem::path(req.path).replace_extension(".png").string();
  td::engine::writeFileAtomic(req.path, fig::recipeToJson(r).dump(2) + "\n");
}

void StudioApp::resize(int width, int height) {
  std::lock_guard<FrameGate> hold(m_gate);
  m_gl->context->makeCurrent();
  m_gl->context->resize(width, height);
}

void StudioApp::updateCameraTexture() {
  const auto& scene = m_session->scene();
  if (scene.get() == m_gl->cameraScene) return;
  m_gl->cameraScene = scene.get();
  m_gl->camera.reset();
  if (scene && scene->camera.width > 0) m_gl->camera = std::make_unique<R::imgui::GlTexture>(scene->camera);
  m_ctx.cameraTexture = m_gl->camera ? m_gl->camera->id() : nullptr;
}

void StudioApp::handleShortcuts(const std::vector<InputEvent>& events) {
  // From the events this frame delivered (every tap counts), never from polled key state. While a
  // text field has the keyboard (as of the last frame), keys and characters belong to it.
  const ImGuiIO& io = ImGui::GetIO();
  for (const InputEvent& e : events) {
    if (e.type == InputEvent::Type::kChar) {
      if (e.codepoint == '?' && !io.WantTextInput) m_commands.push(cmd::ToggleHelp{});
      continue;
    }
    if (!e.down) continue;
    if (e.key == GLFW_KEY_Q && (e.mods & GLFW_MOD_CONTROL)) m_quit = true;
    if (io.WantTextInput) continue;
    switch (e.key) {
      case GLFW_KEY_LEFT: m_commands.push(cmd::StepScene{-1}); break;
      case GLFW_KEY_RIGHT: m_commands.push(cmd::StepScene{1}); break;
      case GLFW_KEY_UP: m_commands.push(cmd::StepBy{1}); break;
      case GLFW_KEY_DOWN: m_commands.push(cmd::StepBy{-1}); break;
      case GLFW_KEY_HOME: m_commands.push(cmd::SetStep{0}); break;
      case GLFW_KEY_END: m_commands.push(cmd::SetStep{1 << 20}); break;
      case GLFW_KEY_SPACE:
        if (!e.repeat) m_commands.push(cmd::TogglePlay{});
        break;
      case GLFW_KEY_ESCAPE: m_commands.push(cmd::CancelAll{}); break;
      case GLFW_KEY_F1:
        if (!e.repeat) m_commands.push(cmd::ToggleHelp{});
        break;
      default: break;
    }
  }
}

bool StudioApp::frame() {
  const auto t0 = Clock::now();
  const double cpu0 = threadCpuMs();
  FrameProfile prof;
  // The whole frame holds the gate: ImGui's current context and the GL function table are shared
  // with the export thread's figure frames.
  std::lock_guard<FrameGate> hold(m_gate);
  prof.waitGate = msBetween(t0, Clock::now());
  m_gl->context->makeCurrent();
  ImGui::SetCurrentContext(m_gl->imgui);
  m_gl->context->pollEvents();
  if (m_gl->context->shouldClose()) m_quit = true;
  ImGuiIO& io = ImGui::GetIO();
  const double dt = m_options.fixedDeltaTime || m_frameCount == 0 ? 1.0 / 60.0 : std::max(1e-4, m_lastFrameMs / 1000.0);
  if (m_export) {
    for (const auto& [path, error] : m_export->takeFinished()) m_session->exportFinished(path, error);
    m_session->setExportStatus(m_export->status());
  }
  // Frame start: the previous frame's commands, then what they asked of the app.
  m_session->beginFrame(m_commands, dt);
  for (const auto& request : m_session->takeExportRequests()) {
    try {
      startExport(request);
      if (request.kind == ExportRequest::Kind::kRecipe) m_session->exportFinished(request.path, "");
    } catch (const std::exception& e) {
      m_session->reportError(e.what());
    }
  }
  if (m_session->takeExportCancel() && m_export) m_export->cancel();
  if (m_export) m_session->setExportStatus(m_export->status());  // one started just now shows
  updateCameraTexture();
  const auto tSession = Clock::now();
  prof.session = msBetween(t0, tSession);
  if (m_gl->glfwBackend) {
    ImGui_ImplGlfw_NewFrame();
  } else {
    io.DisplaySize = ImVec2(float(m_gl->context->width()), float(m_gl->context->height()));
    io.DisplayFramebufferScale = ImVec2(1, 1);
  }
  // OSMesa has no clock of its own; GLFW keeps real time so key repeat matches the user's hand.
  if (!m_gl->glfwBackend) io.DeltaTime = 1.0f / 60.0f;
  bool shotThisFrame = false;
  if (m_script) {
    try {
      ScriptDriver::Hooks hooks;
      hooks.settle = [this](double s) { return m_session->settle(s); };
      hooks.screenshot = [this, &shotThisFrame](const std::string& p) {
        m_shots.push_back(p);
        shotThisFrame = true;
      };
      hooks.quit = [this] { m_quit = true; };
      hooks.key = [this](int key, bool down, int mods) { m_input.pushKey(key, down, mods); };
      hooks.character = [this](unsigned c) { m_input.pushChar(c); };
      hooks.pendingInput = [this] { return m_input.pending(); };
      m_script->beforeFrame(io, hooks);
    } catch (const std::exception& e) {
      m_scriptError = e.what();
      TD_WARN("studio script: " << e.what());
      m_script.reset();
      m_quit = true;
    }
  }
  (void)shotThisFrame;
  const std::vector<InputEvent> events = m_input.deliver(io);
  R::imgui::gl3NewFrame();
  ImGui::NewFrame();
  td::panels::beginLayoutFrame();
  handleShortcuts(events);
  td::panels::MenuActions actions;
  td::panels::drawMenuBar(m_panels, *m_session, m_commands, *m_browser, actions);
  m_browser->draw(*m_session, m_commands);
  for (auto& p : m_panels) {
    if (!p->open) continue;
    const auto tp = Clock::now();
    p->draw(*m_session, m_commands, m_ctx);
    prof.panels.emplace_back(p->name(), msBetween(tp, Clock::now()));
  }
  td::panels::drawStatusBar(*m_session, m_ctx);
  td::panels::drawWhatIfBanner(*m_session, m_commands);
  td::panels::drawErrors(*m_session, m_commands);
  td::panels::drawHelp(*m_session, m_commands);
  if (actions.quit) m_quit = true;
  if (actions.resetLayout) td::panels::requestLayoutReset();
  ImGui::Render();
  // A saved layout (imgui.ini) is checked once its windows exist: one that puts a panel off
  // screen or tiles on top of each other is replaced by the tiling layout.
  if (m_layoutChecks > 0 && --m_layoutChecks == 0) {
    std::map<std::string, R::Rect> rects;
    for (const auto& p : m_panels)
      if (const ImGuiWindow* w = ImGui::FindWindowByName(p->name()); w && p->open && w->Active)
        rects[p->name()] = {w->Pos.x, w->Pos.y, w->Size.x, w->Size.y};
    if (!td::panels::layoutValid(rects, io.DisplaySize, td::panels::menuBarHeight(),
                                 td::panels::statusBarHeight())) {
      TD_WARN("studio: the saved window layout does not fit this display; using the tiling layout");
      td::panels::requestLayoutReset();
    }
  }
  const auto tBuild = Clock::now();
  prof.build = msBetween(tSession, tBuild);
  prof.vertices = ImGui::GetDrawData()->TotalVtxCount;
  for (int i = 0; i < ImGui::GetDrawData()->CmdListsCount; ++i)
    prof.drawCalls += ImGui::GetDrawData()->CmdLists[i]->CmdBuffer.Size;
  glViewport(0, 0, m_gl->context->width(), m_gl->context->height());
  // The clear colour is ImGui's (opaque) window background: panel windows (panels/canvas.hpp)
  // leave their resize-grip corner to it, and their whole background where nothing lies beneath.
  const ImVec4 bg = ImGui::GetStyle().Colors[ImGuiCol_WindowBg];
  glClearColor(bg.x, bg.y, bg.z, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  ImDrawData* drawData = ImGui::GetDrawData();
  prof.backgroundsSkipped = R::imgui::dropRedundantBackgrounds(*drawData);
  // Unchanged windows from textures too, unless the canvas cache is off (--no-cache,
  // TD_STUDIO_NO_RENDER_CACHE=1: everything drawn every frame).
  m_gl->copier->cacheUnchangedWindows(td::panels::RenderCache::enabled(), bg);
  prof.imagesCopied = m_gl->copier->copyOpaqueImagesFirst(*drawData);
  prof.windowsCopied = m_gl->copier->windowsCopied();
  R::imgui::gl3RenderDrawData(drawData);
  if (m_options.finishGl) glFinish();
  const auto tRender = Clock::now();
  prof.render = msBetween(tBuild, tRender);
  td::panels::swapProbes();
  const bool lastFrame = m_options.frames > 0 && m_frameCount + 1 >= m_options.frames;
  if (lastFrame && !m_options.screenshot.empty()) m_shots.push_back(m_options.screenshot);
  if (!m_shots.empty() || m_keepFrame) {
    const auto rgba = m_gl->context->readRgba();
    R::Image8 img;
    img.width = m_gl->context->width();
    img.height = m_gl->context->height();
    img.channels = 3;
    img.pixels.resize(size_t(img.width) * img.height * 3);
    for (size_t i = 0, n = size_t(img.width) * img.height; i < n; ++i)
      for (int c = 0; c < 3; ++c) img.pixels[i * 3 + c] = rgba[i * 4 + c];
    for (const auto& p : m_shots) R::writePng(p, img);
    m_shots.clear();
    m_lastFrame = std::move(img);
  }
  m_gl->context->swapBuffers();
  ++m_frameCount;
  const auto tEnd = Clock::now();
  prof.present = msBetween(tRender, tEnd);
  prof.total = msBetween(t0, tEnd);
  prof.cpu = threadCpuMs() - cpu0;
  m_profile = std::move(prof);
  m_lastFrameMs = m_profile.total;
  m_ctx.frameMs = m_lastFrameMs;
  if (lastFrame) m_quit = true;
  return !m_quit;
}

int StudioApp::run() {
  // With a screenshot and a frame budget but no script, let the work finish first so the picture
  // shows the plans rather than "planning ...".
  const bool settleFirst = !m_script && m_options.frames > 0 && !m_options.screenshot.empty();
  while (true) {
    if (settleFirst && m_frameCount == std::max(0, m_options.frames - 4)) m_session->settle(120);
    if (!frame()) break;
  }
  return m_scriptError.empty() ? 0 : 1;
}

}  // namespace td::app
