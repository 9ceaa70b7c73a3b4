// Exclusive lock on an output folder (flock on DIR/.trajdiff.lock), held for a process's lifetime.
#pragma once
#include <string>

namespace td::engine {

// Holds an exclusive, non-blocking flock(2) on `<dir>/.trajdiff.lock` until destroyed (or the process
// exits, when the kernel drops it: a killed process never leaves a stale lock). A second process that
// asks for the same folder gets an Error naming the holder, e.g.
//   "out/: in use by another trajdiff process (pid 4242: trajdiff gen --out out --logs 3 ...);
//    wait for it to finish or use another folder".
// The lock file is created empty and left in place (removing it would race with a waiting process);
// the holder is found through /proc/locks, so the file's bytes never depend on who held it.
class DirLock {
 public:
  DirLock() = default;
  // Creates `dir` if needed, then takes the lock. Throws td::engine::Error when it is held elsewhere
  // or the lock file cannot be made.
  explicit DirLock(const std::string& dir);
  ~DirLock();
  DirLock(DirLock&& other) noexcept;
  DirLock& operator=(DirLock&& other) noexcept;
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

  bool held() const { return m_fd >= 0; }
  const std::string& path() const { return m_path; }

 private:
  int m_fd = -1;
  std::string m_path;
};

// The lock file's name inside a locked folder (readers of a folder skip it).
constexpr const char* kDirLockName = ".trajdiff.lock";

// "pid N: <command line>" of the process holding the flock on `lockFile`, or "" when it cannot be told
// (no /proc, another pid namespace). Reads /proc/locks and /proc/<pid>/cmdline.
std::string describeLockHolder(const std::string& lockFile);

}  // namespace td::engine
