// Local multi-process launcher (posix_spawn of /proc/self/exe, one process group for the ranks).
#include "app/lib_launch.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <iostream>
#include <thread>

#include "engine/core/error.hpp"

extern char** environ;

namespace td::app {

namespace {
std::atomic<int> g_interrupts{0};
extern "C" void onLauncherSigint(int) { g_interrupts.fetch_add(1); }
}  // namespace

int freeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw engine::Error(std::string("cannot open a socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    throw engine::Error("cannot find a free loopback port: " + err);
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

int launchLocalRanks(int nproc, const std::vector<std::string>& args) {
  if (nproc < 1) throw engine::UsageError("--nproc must be >= 1");
  const int port = freeLoopbackPort();
  std::vector<std::string> baseEnv;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    const std::string key = kv.substr(0, kv.find('='));
    if (key == "RANK" || key == "WORLD_SIZE" || key == "LOCAL_RANK" || key == "LOCAL_WORLD_SIZE" ||
        key == "MASTER_ADDR" || key == "MASTER_PORT")
      continue;
    baseEnv.push_back(kv);
  }

  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // The ranks get a process group of their own: a terminal Ctrl-C reaches the launcher only, which
  // forwards exactly one SIGINT (a second one would kill a rank before it saved).
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  // The same arguments for every rank.
  std::string self = "/proc/self/exe", name = "trajdiff";
  std::vector<std::string> argStore = args;
  std::vector<char*> argv{name.data()};
  for (auto& s : argStore) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::vector<pid_t> pids;
  pid_t group = 0;
  for (int r = 0; r < nproc; ++r) {
    std::vector<std::string> env = baseEnv;
    env.push_back("RANK=" + std::to_string(r));
    env.push_back("LOCAL_RANK=" + std::to_string(r));
    env.push_back("WORLD_SIZE=" + std::to_string(nproc));
    env.push_back("LOCAL_WORLD_SIZE=" + std::to_string(nproc));
    env.push_back("MASTER_ADDR=127.0.0.1");
    env.push_back("MASTER_PORT=" + std::to_string(port));
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    if (group != 0) posix_spawnattr_setpgroup(&attr, group);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, self.c_str(), nullptr, &attr, argv.data(), envp.data());
    if (rc != 0) {
      for (pid_t p : pids) ::kill(p, SIGTERM);
      for (pid_t p : pids) ::waitpid(p, nullptr, 0);
      posix_spawnattr_destroy(&attr);
      throw engine::Error(std::string("cannot start rank ") + std::to_string(r) + ": " + std::strerror(rc));
    }
    if (group == 0) group = pid;
    pids.push_back(pid);
  }
  posix_spawnattr_destroy(&attr);

  g_interrupts = 0;
  auto previous = std::signal(SIGINT, onLauncherSigint);
  auto previousTerm = std::signal(SIGTERM, onLauncherSigint);  // SIGTERM stops the ranks like Ctrl-C
  int forwarded = 0, result = 0;
  std::vector<bool> done(pids.size(), false);
  size_t running = pids.size();
  while (running > 0) {
    if (g_interrupts > forwarded) {
      // First Ctrl-C: every rank finishes its step, saves and exits; a second one kills them.
      ::kill(-group, forwarded == 0 ? SIGINT : SIGKILL);
      forwarded = g_interrupts;
    }
    int status = 0;
    const pid_t p = ::waitpid(-group, &status, WNOHANG);
    if (p <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    for (size_t i = 0; i < pids.size(); ++i)
      if (pids[i] == p && !done[i]) done[i] = true, --running;
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code != 0 && result == 0) {
      result = code;
      std::cerr << "trajdiff: rank " << (std::find(pids.begin(), pids.end(), p) - pids.begin()) << " exited with "
                << code << "; stopping the other ranks\n";
      // SIGKILL: SIGTERM would ask them to finish a step whose all-reduce waits on the failed rank.
      for (size_t i = 0; i < pids.size(); ++i)
        if (!done[i]) ::kill(pids[i], SIGKILL);
    }
  }
  std::signal(SIGINT, previous);
  std::signal(SIGTERM, previousTerm);
  return result >= 128 ? 1 : result;
}

}  // namespace td::app
