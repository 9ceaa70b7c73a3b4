// Crash-safe file writes (temp + rename), whole-file reads with clear errors, durable folder updates.
#include "engine/core/atomic_file.hpp"
#include "engine/core/durable_fs.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/core/error.hpp"

namespace td::engine {
namespace fs = std::filesystem;

namespace {
std::string tempNameFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}
void fsyncPath(const std::string& p) {
  int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(p, std::string("cannot open to fsync: ") + std::strerror(errno));
  const int rc = ::fsync(fd), err = errno;
  ::close(fd);
  if (rc != 0) throw InputError(p, std::string(err == ENOSPC ? "disk full: " : "fsync failed: ") + std::strerror(err));
}
std::string parentOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}
}  // namespace

void fsyncDirectory(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw InputError(dir, std::string("cannot open folder to fsync: ") + std::strerror(errno));
  const int rc = ::fsync(fd), err = errno;
  ::close(fd);
  // Some file systems do not support fsync on folders (EINVAL); the rename is still atomic there.
  if (rc != 0 && err != EINVAL) throw InputError(dir, std::string("fsync failed: ") + std::strerror(err));
}

void replaceWithSymlink(const std::string& link, const std::string& target) {
  const std::string tmp = tempNameFor(link);
  if (::symlink(target.c_str(), tmp.c_str()) != 0)
    throw InputError(link, std::string("cannot create a symbolic link: ") + std::strerror(errno));
  if (::rename(tmp.c_str(), link.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(link, std::string("cannot rename the new link into place: ") + std::strerror(err));
  }
  fsyncDirectory(parentOf(link));
}

void writeFileAtomicWith(const std::string& path,
                         const std::function<void(const std::string&)>& writer) {
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const std::string tmp = tempNameFor(path);
  try {
    writer(tmp);
    fsyncPath(tmp);
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw InputError(path, "cannot rename temporary file into place: " + ec.message());
    // The rename lives in the folder's entries: fsync the folder too, so that after a power cut the
    // path holds the new file (not the old one, nor nothing).
    fsyncDirectory(parentOf(path));
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void writeFileAtomic(const std::string& path, const std::string& bytes) {
  writeFileAtomicWith(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp, std::string("cannot open for writing: ") + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    out.close();
    if (!out) throw InputError(tmp, "write failed (disk full or file size limit?)");
  });
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, "read failed");
  return ss.str();
}

}  // namespace td::engine
