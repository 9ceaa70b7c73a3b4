// The studio's export thread: PNG figures and MP4 denoising videos of the current scene rendered
// off the UI thread through the same path as `trajdiff render` (renderers/figure: renderFigure on
// an OSMesa context of the thread's own, VideoWriter), with progress and cancel; files are written
// to a temp name and renamed. A FrameGate takes turns between the UI frame and export frames
// because ImGui 1.86's current context and renderers/gl's function table are process-wide.
#pragma once
#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "renderers/figure/figure.hpp"
#include "studio/view_state.hpp"

namespace td::app {

using td::studio::ExportStatus;

// A first-come-first-served lock (ticket lock): the UI thread holds it for one frame, the export
// thread for one figure frame, so neither can starve the other.
class FrameGate {
 public:
  void lock();
  void unlock();

 private:
  std::mutex m_mutex;
  std::condition_variable m_cv;
  uint64_t m_next = 0, m_serving = 0;
};

// One export: the figure options (views, size, step for a PNG, styling), the scene and the runs it
// shows (immutable values shared with the session, so the thread reads them safely).
struct ExportTask {
  std::string path;
  bool video = false;
  double fps = 4;
  td::render::figure::FigureOptions options;
  std::shared_ptr<const td::render::figure::SceneVisual> scene;
  std::vector<std::shared_ptr<const td::render::figure::ModelRun>> runs;
};

// The frames a task renders: one PNG at options.step, or one video frame per trace entry 0..S
// (the order `trajdiff render --video-mode steps` writes).
std::vector<int> exportSteps(const ExportTask& task);

class ExportThread {
 public:
  explicit ExportThread(FrameGate& gate);
  ~ExportThread();  // cancels the running export (its temp file is removed) and joins
  ExportThread(const ExportThread&) = delete;
  ExportThread& operator=(const ExportThread&) = delete;

  // Queues `task` (one runs at a time, the rest wait their turn).
  void start(ExportTask task);
  // Stops the running export after its current frame and drops the queued ones.
  void cancel();
  ExportStatus status() const;
  // Exports that ended since the last call: (path, error); error is "" on success, "cancelled"
  // when cancelled.
  std::vector<std::pair<std::string, std::string>> takeFinished();
  // Tests: blocks until nothing runs or waits (false on timeout).
  bool waitIdle(double seconds) const;

 private:
  void loop();
  bool run(const ExportTask& task);  // false when cancelled

  FrameGate& m_gate;
  mutable std::mutex m_mutex;
  mutable std::condition_variable m_cv;
  std::deque<ExportTask> m_queue;
  ExportStatus m_status;
  std::vector<std::pair<std::string, std::string>> m_finished;
  std::atomic<bool> m_cancel{false};
  bool m_stop = false, m_active = false;  // m_active: a task is rendering
  class Renderer;
  std::unique_ptr<Renderer> m_renderer;  // made, used and released on the thread, inside the gate
  std::thread m_thread;
};

}  // namespace td::app
