// The studio's export thread and the frame gate (see studio_export.hpp).
#include "app/studio_export.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>

#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "renderers/figure/figure_render.hpp"
#include "renderers/gl/gl_api.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::app {

namespace fig = td::render::figure;
namespace R = td::render;

void osmesaFinish();  // studio_export_osmesa.cpp

// The export thread's own OSMesa context and ImGui context. submit() (inside the gate) builds the
// figure's draw lists and queues its GL work; collect() (outside it) waits for llvmpipe to
// rasterise and copies the pixels, so the UI frame waits only for the first half. Same drawing as
// renderFigure (renderers/figure): drawFigure into the background draw list of one ImGui frame.
class ExportThread::Renderer {
 public:
  explicit Renderer(int w, int h) {
    R::gl::ContextOptions o;
    o.width = w;
    o.height = h;
    // llvmpipe starts the context's rasteriser threads here and they inherit this thread's nice
    // value: niced, they yield the two cores to the window's own rasterisers, so export frames
    // slow down instead of the UI. This thread returns to its own priority at once (it holds the
    // frame gate while building a frame: no priority inversion there).
    const auto tid = pid_t(syscall(SYS_gettid));
    errno = 0;
    const int nice0 = getpriority(PRIO_PROCESS, id_t(tid));
    const bool niced =
        errno == 0 && setpriority(PRIO_PROCESS, id_t(tid), std::min(nice0 + 10, 19)) == 0;
    try {
      m_gl = R::gl::makeOsmesaContext(o);
    } catch (...) {
      if (niced) setpriority(PRIO_PROCESS, id_t(tid), nice0);
      throw;
    }
    if (niced) setpriority(PRIO_PROCESS, id_t(tid), nice0);
    ImGuiContext* previous = ImGui::GetCurrentContext();
    m_imgui = ImGui::CreateContext();
    ImGui::SetCurrentContext(m_imgui);
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;
    io.LogFilename = nullptr;
    io.Fonts->AddFontDefault();
    const bool ok = R::imgui::gl3Init("#version 330 core");
    ImGui::SetCurrentContext(previous);
    if (!ok) throw td::engine::Error("export: ImGui OpenGL3 backend failed to initialise");
  }
  ~Renderer() {
    m_gl->makeCurrent();
    ImGuiContext* previous = ImGui::GetCurrentContext();
    ImGui::SetCurrentContext(m_imgui);
    R::imgui::gl3Shutdown();
    ImGui::DestroyContext(m_imgui);
    ImGui::SetCurrentContext(previous == m_imgui ? nullptr : previous);
  }
  void submit(const fig::FigureOptions& o, const fig::SceneVisual& scene,
              const std::vector<fig::ModelRun>& runs) {
    if (o.width <= 0 || o.height <= 0 || o.width > 16384 || o.height > 16384)
      throw td::engine::Error("figure size " + std::to_string(o.width) + "x" +
                              std::to_string(o.height) + " is out of range (1..16384)");
    if (m_gl->width() != o.width || m_gl->height() != o.height) m_gl->resize(o.width, o.height);
    m_gl->makeCurrent();
    ImGuiContext* previous = ImGui::GetCurrentContext();
    ImGui::SetCurrentContext(m_imgui);
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(float(o.width), float(o.height));
    io.DeltaTime = 1.0f / 60.0f;
    // GL keeps a deleted texture alive until the queued draws that use it are done.
    R::imgui::GlTexture camera;
    if (scene.camera.width > 0) camera = R::imgui::GlTexture(scene.camera);
    R::imgui::gl3NewFrame();
    ImGui::NewFrame();
    try {
      fig::drawFigure(*ImGui::GetBackgroundDrawList(), o, scene, runs, camera.id());
    } catch (...) {
      ImGui::EndFrame();
      ImGui::SetCurrentContext(previous);
      throw;
    }
    ImGui::Render();
    glViewport(0, 0, o.width, o.height);
    const ImVec4 c = ImGui::ColorConvertU32ToFloat4(o.style.background);
    glClearColor(c.x, c.y, c.z, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    R::imgui::gl3RenderDrawData(ImGui::GetDrawData());
    glFlush();  // llvmpipe starts rasterising now
    ImGui::SetCurrentContext(previous);
  }
  // Outside the gate: this thread's OSMesa context is still current (contexts are per thread).
  R::Image8 collect() {
    osmesaFinish();
    const auto rgba = m_gl->readRgba();
    R::Image8 out;
    out.width = m_gl->width();
    out.height = m_gl->height();
    out.channels = 3;
    out.pixels.resize(size_t(out.width) * out.height * 3);
    for (size_t i = 0, n = size_t(out.width) * out.height; i < n; ++i)
      for (int ch = 0; ch < 3; ++ch) out.pixels[i * 3 + ch] = rgba[i * 4 + ch];
    return out;
  }

 private:
  std::unique_ptr<R::gl::GlContext> m_gl;
  ImGuiContext* m_imgui = nullptr;
};

void FrameGate::lock() {
  std::unique_lock<std::mutex> lock(m_mutex);
  const uint64_t ticket = m_next++;
  m_cv.wait(lock, [&] { return m_serving == ticket; });
}

void FrameGate::unlock() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    ++m_serving;
  }
  m_cv.notify_all();
}

namespace {
// Holds the gate for one scope.
struct GateHold {
  explicit GateHold(FrameGate& g) : gate(g) { gate.lock(); }
  ~GateHold() { gate.unlock(); }
  FrameGate& gate;
};
}  // namespace

std::vector<int> exportSteps(const ExportTask& t) {
  if (!t.video) return {t.options.step};
  std::vector<int> s;
  const int n = t.runs.empty() ? 0 : t.runs.front()->plan.trace.numSteps;
  for (int e = 0; e <= n; ++e) s.push_back(e);
  return s;
}

ExportThread::ExportThread(FrameGate& gate) : m_gate(gate), m_thread([this] { loop(); }) {}

ExportThread::~ExportThread() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
    m_queue.clear();
  }
  m_cancel = true;
  m_cv.notify_all();
  m_thread.join();
}

void ExportThread::start(ExportTask task) {
  if (task.path.empty()) throw td::engine::Error("export: no output path");
  if (!task.scene || task.runs.empty()) throw td::engine::Error("export: no plan to export yet");
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_queue.push_back(std::move(task));
    m_status.running = true;
    m_status.queued = m_queue.size();
  }
  m_cv.notify_all();
}

void ExportThread::cancel() {
  std::lock_guard<std::mutex> lock(m_mutex);
  for (const auto& t : m_queue) m_finished.emplace_back(t.path, "cancelled");
  m_queue.clear();
  m_status.queued = 0;
  m_status.running = m_active;
  m_cancel = true;
  m_cv.notify_all();
}

ExportStatus ExportThread::status() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_status;
}

std::vector<std::pair<std::string, std::string>> ExportThread::takeFinished() {
  std::lock_guard<std::mutex> lock(m_mutex);
  return std::exchange(m_finished, {});
}

bool ExportThread::waitIdle(double seconds) const {
  std::unique_lock<std::mutex> lock(m_mutex);
  return m_cv.wait_for(lock, std::chrono::duration<double>(seconds),
                       [&] { return !m_status.running; });
}

void ExportThread::loop() {
  for (;;) {
    ExportTask task;
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_cv.wait(lock, [&] { return m_stop || !m_queue.empty(); });
      if (m_stop) break;
      task = std::move(m_queue.front());
      m_queue.pop_front();
      m_active = true;
      m_cancel = false;
      m_status.path = task.path;
      m_status.done = 0;
      m_status.total = int(exportSteps(task).size());
      m_status.queued = m_queue.size();
    }
    std::string error;
    try {
      if (!run(task)) error = "cancelled";
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (error.empty()) TD_INFO("studio: exported " << task.path);
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      m_finished.emplace_back(task.path, error);
      m_active = false;
      m_status.running = !m_queue.empty();
      m_status.queued = m_queue.size();
    }
    m_cv.notify_all();
  }
  // The OSMesa and ImGui contexts were made on this thread: released here, inside the gate.
  GateHold hold(m_gate);
  m_renderer.reset();
}

bool ExportThread::run(const ExportTask& task) {
  const auto steps = exportSteps(task);
  std::vector<fig::ModelRun> runs;
  for (const auto& r : task.runs) runs.push_back(*r);
  std::unique_ptr<fig::VideoWriter> video;
  if (task.video)
    video = std::make_unique<fig::VideoWriter>(task.path, task.options.width, task.options.height,
                                               task.fps);
  for (size_t i = 0; i < steps.size(); ++i) {
    if (m_cancel) return false;  // the unfinished video's temp file goes with the writer
    fig::FigureOptions o = task.options;
    o.step = steps[i];
    {
      // Only building the frame holds the gate; rasterising, encoding and writing run beside the
      // UI.
      GateHold hold(m_gate);
      if (!m_renderer) m_renderer = std::make_unique<Renderer>(o.width, o.height);
      m_renderer->submit(o, *task.scene, runs);
    }
    const td::render::Image8 img = m_renderer->collect();
    if (video)
      video->add(img);
    else
      td::render::writePng(task.path, img);  // temp name, then rename
    std::lock_guard<std::mutex> lock(m_mutex);
    m_status.done = int(i + 1);
  }
  if (video) video->close();
  return true;
}

}  // namespace td::app
