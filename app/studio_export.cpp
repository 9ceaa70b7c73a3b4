// The studio's export thread and the frame gate (see studio_export.hpp).
#include "app/studio_export.hpp"

#include <chrono>

#include "engine/core/error.hpp"
#include "engine/core/log.hpp"

namespace td::app {

namespace fig = td::render::figure;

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
    td::render::Image8 img;
    {
      // Only the figure's ImGui/GL work holds the gate; encoding and writing run beside the UI.
      GateHold hold(m_gate);
      if (!m_renderer)
        m_renderer = std::make_unique<td::render::imgui::OffscreenImGui>(o.width, o.height);
      img = fig::renderFigure(*m_renderer, o, *task.scene, runs);
    }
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
