// The studio's worker thread: runs loading, inference and evaluation jobs off the UI thread under
// c10::InferenceMode, interactive jobs before background ones, each cancelable, with progress.
#pragma once
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace td::studio {

// What a running job sees: a cancel flag to poll between units of work and a progress setter.
class JobContext {
 public:
  bool cancelled() const { return m_cancel->load(); }
  void setProgress(double fraction) { m_progress->store(fraction); }

 private:
  friend class Worker;
  std::shared_ptr<std::atomic<bool>> m_cancel;
  std::shared_ptr<std::atomic<double>> m_progress;
};

// A job runs on the worker; what it returns is applied on the UI thread (Worker::drain), so the
// session's state is only ever touched by one thread.
using Completion = std::function<void()>;
using Job = std::function<Completion(JobContext&)>;

enum class JobPriority { kInteractive, kBackground };

class Worker {
 public:
  Worker();
  ~Worker();  // cancels everything, joins the thread
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  // Queues a job; returns its id. `group` names jobs that cancel() can drop together.
  uint64_t submit(const std::string& label, const std::string& group, JobPriority priority,
                  Job job);
  // Drops queued jobs of `group` and asks the running one of that group to stop.
  void cancel(const std::string& group);
  void cancelAll();
  // Runs the completions of finished jobs on the calling (UI) thread; returns how many ran.
  // A job that threw posts its error to `onError` instead.
  int drain(const std::function<void(const std::string& label, const std::string& error)>& onError);

  // For the status bar: the running job's label and progress, the number queued.
  struct Status {
    std::string running;
    double progress = 0;
    size_t queued = 0;
    bool idle() const { return running.empty() && queued == 0; }
  };
  Status status() const;
  // Blocks until no job is queued or running and no completion waits (tests, scripted frames).
  // Returns false on timeout.
  bool waitIdle(double timeoutSeconds) const;

 private:
  struct Entry {
    uint64_t id;
    std::string label, group;
    Job job;
    std::shared_ptr<std::atomic<bool>> cancel;
  };
  struct Done {
    std::string label, error;
    Completion completion;
  };
  void loop();

  mutable std::mutex m_mutex;
  mutable std::condition_variable m_cv, m_idleCv;
  std::deque<Entry> m_interactive, m_background;
  std::vector<Done> m_done;
  std::string m_runningLabel, m_runningGroup;
  std::shared_ptr<std::atomic<bool>> m_runningCancel;
  std::shared_ptr<std::atomic<double>> m_progress = std::make_shared<std::atomic<double>>(0.0);
  uint64_t m_nextId = 1;
  bool m_stop = false;
  std::thread m_thread;
};

}  // namespace td::studio
