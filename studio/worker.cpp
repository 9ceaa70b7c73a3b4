// The studio's worker thread (see worker.hpp).
#include "studio/worker.hpp"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <chrono>
#include <exception>

#include "engine/core/cpu_topology.hpp"

namespace td::studio {

Worker::Worker() : m_thread([this] { loop(); }) {}

Worker::~Worker() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
    m_interactive.clear();
    m_background.clear();
    if (m_runningCancel) m_runningCancel->store(true);
  }
  m_cv.notify_all();
  m_thread.join();
}

uint64_t Worker::submit(const std::string& label, const std::string& group, JobPriority priority,
                        Job job) {
  std::lock_guard<std::mutex> lock(m_mutex);
  Entry e{m_nextId++, label, group, std::move(job), std::make_shared<std::atomic<bool>>(false)};
  (priority == JobPriority::kInteractive ? m_interactive : m_background).push_back(std::move(e));
  m_cv.notify_all();
  return m_nextId - 1;
}

void Worker::cancel(const std::string& group) {
  std::lock_guard<std::mutex> lock(m_mutex);
  for (auto* q : {&m_interactive, &m_background})
    for (auto it = q->begin(); it != q->end();) it = it->group == group ? q->erase(it) : it + 1;
  if (m_runningCancel && m_runningGroup == group) m_runningCancel->store(true);
  m_idleCv.notify_all();
}

void Worker::cancelAll() {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_interactive.clear();
  m_background.clear();
  if (m_runningCancel) m_runningCancel->store(true);
  m_idleCv.notify_all();
}

int Worker::drain(
    const std::function<void(const std::string& label, const std::string& error)>& onError) {
  std::vector<Done> done;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    done.swap(m_done);
  }
  for (auto& d : done) {
    if (!d.error.empty()) {
      onError(d.label, d.error);
      continue;
    }
    try {
      if (d.completion) d.completion();
    } catch (const std::exception& e) {
      onError(d.label, e.what());
    }
  }
  if (!done.empty()) m_idleCv.notify_all();
  return int(done.size());
}

Worker::Status Worker::status() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  Status s;
  s.running = m_runningLabel;
  s.progress = m_progress->load();
  s.queued = m_interactive.size() + m_background.size();
  return s;
}

bool Worker::waitIdle(double timeoutSeconds) const {
  std::unique_lock<std::mutex> lock(m_mutex);
  return m_idleCv.wait_for(
      lock, std::chrono::duration<double>(timeoutSeconds), [this] {
        return m_runningLabel.empty() && m_interactive.empty() && m_background.empty();
      });
}

void Worker::loop() {
  // Inference mode is thread-local: set once on this thread, every job runs under it.
  c10::InferenceMode inference;
  // Every core this process may use but one, which the UI thread keeps.
  at::set_num_threads(std::max(1, td::engine::physicalCoresAvailable() - 1));
  for (;;) {
    Entry e;
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_cv.wait(lock, [this] { return m_stop || !m_interactive.empty() || !m_background.empty(); });
      if (m_stop) return;
      auto& q = m_interactive.empty() ? m_background : m_interactive;
      e = std::move(q.front());
      q.pop_front();
      m_runningLabel = e.label;
      m_runningGroup = e.group;
      m_runningCancel = e.cancel;
      m_progress->store(0.0);
    }
    JobContext ctx;
    ctx.m_cancel = e.cancel;
    ctx.m_progress = m_progress;
    Done d;
    d.label = e.label;
    try {
      d.completion = e.job(ctx);
    } catch (const std::exception& ex) {
      d.error = ex.what();
    } catch (...) {
      d.error = "unknown failure";
    }
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      // A cancelled job's result is stale: drop it (its error too).
      if (!e.cancel->load()) m_done.push_back(std::move(d));
      m_runningLabel.clear();
      m_runningGroup.clear();
      m_runningCancel.reset();
    }
    m_idleCv.notify_all();
  }
}

}  // namespace td::studio
