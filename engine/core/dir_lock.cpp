// Output-folder locks: flock(2) on DIR/.trajdiff.lock, the holder named from /proc/locks.
#include "engine/core/dir_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/core/error.hpp"

namespace td::engine {
namespace fs = std::filesystem;

std::string describeLockHolder(const std::string& lockFile) {
  struct stat st {};
  if (::stat(lockFile.c_str(), &st) != 0) return "";
  // /proc/locks lines: "1: FLOCK  ADVISORY  WRITE 4242 08:01:1234567 0 EOF"; waiters carry "->".
  std::ifstream in("/proc/locks");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string id, kind, advisory, mode, pid, where;
    if (!(ls >> id >> kind)) continue;
    if (kind == "->") continue;
    if (kind != "FLOCK" || !(ls >> advisory >> mode >> pid >> where)) continue;
    unsigned maj = 0, min = 0;
    unsigned long long ino = 0;
    if (std::sscanf(where.c_str(), "%x:%x:%llu", &maj, &min, &ino) != 3) continue;
    if (ino != static_cast<unsigned long long>(st.st_ino) || maj != major(st.st_dev) || min != minor(st.st_dev))
      continue;
    std::ifstream cmd("/proc/" + pid + "/cmdline", std::ios::binary);
    std::string argv((std::istreambuf_iterator<char>(cmd)), std::istreambuf_iterator<char>());
    while (!argv.empty() && argv.back() == '\0') argv.pop_back();
    for (char& c : argv)
      if (c == '\0') c = ' ';
    if (argv.size() > 200) argv = argv.substr(0, 200) + " ...";
    return "pid " + pid + (argv.empty() ? "" : ": " + argv);
  }
  return "";
}

DirLock::DirLock(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create the output folder: " + ec.message());
  m_path = (fs::path(dir) / kDirLockName).string();
  m_fd = ::open(m_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (m_fd < 0) throw Error(m_path + ": cannot create the folder's lock file: " + std::strerror(errno));
  if (::flock(m_fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(m_fd);
    m_fd = -1;
    if (err != EWOULDBLOCK) throw Error(m_path + ": cannot lock the output folder: " + std::strerror(err));
    const std::string who = describeLockHolder(m_path);
    throw Error(dir + ": in use by another trajdiff process (" + (who.empty() ? "holder unknown" : who) +
                "); wait for it to finish or use another folder");
  }
}

DirLock::~DirLock() {
  if (m_fd >= 0) ::close(m_fd);  // closing the descriptor drops the flock
}

DirLock::DirLock(DirLock&& o) noexcept : m_fd(o.m_fd), m_path(std::move(o.m_path)) { o.m_fd = -1; }

DirLock& DirLock::operator=(DirLock&& o) noexcept {
  if (this != &o) {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = o.m_fd;
    m_path = std::move(o.m_path);
    o.m_fd = -1;
  }
  return *this;
}

}  // namespace td::engine
