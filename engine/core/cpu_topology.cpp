// CPU affinity and core topology from sched_getaffinity and sysfs.
#include "engine/core/cpu_topology.hpp"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <thread>
#include <utility>

namespace td::engine {

namespace {
bool readInt(const std::string& path, long& out) {
  std::ifstream f(path);
  return static_cast<bool>(f >> out);
}
}  // namespace

std::vector<int> affinityCpus() {
  std::vector<int> cpus;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return cpus;
}

int physicalCores(const std::vector<int>& cpus, const std::string& sysfsCpuRoot) {
  std::set<std::pair<long, long>> cores;
  int unknown = 0;
  for (int c : cpus) {
    const std::string dir = sysfsCpuRoot + "/cpu" + std::to_string(c) + "/topology/";
    long package = 0, core = 0;
    if (readInt(dir + "physical_package_id", package) && readInt(dir + "core_id", core))
      cores.insert({package, core});
    else
      ++unknown;
  }
  return static_cast<int>(cores.size()) + unknown;
}

int physicalCoresAvailable() {
  const int n = physicalCores(affinityCpus());
  if (n > 0) return n;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

int defaultIntraOpThreads() {
  for (const char* name : {"OMP_NUM_THREADS", "MKL_NUM_THREADS"})
    if (const char* v = std::getenv(name); v && *v) return 0;
  return physicalCoresAvailable();
}

}  // namespace td::engine
