// How many cores this process may run on, for the intra-op thread count. LibTorch's default is its own
// count of the machine's physical cores; on this project's 2-core VM it counted one (LibTorch 1.13,
// `torch.__config__.parallel_info()`: at::get_num_threads() 1, hardware_concurrency 2), so every plan
// ran on one thread; and it ignores the CPU affinity mask (taskset, a cgroup cpuset, a cluster job's
// allocation), so a job on part of a machine oversubscribes it.
#pragma once

#include <string>
#include <vector>

namespace td::engine {

// The CPUs in this process's affinity mask (sched_getaffinity), ascending; empty if it cannot be read.
std::vector<int> affinityCpus();

// Distinct physical cores among cpus: (physical_package_id, core_id) pairs from the topology files
// under sysfsCpuRoot (cpuN/topology/...); a CPU whose files cannot be read counts as a core of its own.
// 0 for no CPUs.
int physicalCores(const std::vector<int>& cpus, const std::string& sysfsCpuRoot = "/sys/devices/system/cpu");

// physicalCores(affinityCpus()), or std::thread::hardware_concurrency() when the mask cannot be read
// (at least 1).
int physicalCoresAvailable();

// The intra-op thread count the trajdiff binary starts with: 0 (keep LibTorch's) when OMP_NUM_THREADS or
// MKL_NUM_THREADS is set (LibTorch reads them), else physicalCoresAvailable().
int defaultIntraOpThreads();

}  // namespace td::engine
