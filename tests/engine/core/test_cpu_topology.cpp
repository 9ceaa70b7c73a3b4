// Physical cores from sysfs topology files (a fake tree) and the process's affinity mask.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/core/cpu_topology.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {
void writeCpu(const fs::path& root, int cpu, int package, int core) {
  const fs::path dir = root / ("cpu" + std::to_string(cpu)) / "topology";
  fs::create_directories(dir);
  std::ofstream(dir / "physical_package_id") << package << "\n";
  std::ofstream(dir / "core_id") << core << "\n";
}
}  // namespace

TEST(CpuTopology, CountsDistinctCoresOfTheGivenCpus) {
  const fs::path root = fs::temp_directory_path() / "td_cpu_topology_test";
  fs::remove_all(root);
  // Two packages of two cores with two hardware threads each: CPUs 0-3 on package 0 (cores 0, 1, with
  // siblings 0/2 and 1/3), CPUs 4-7 on package 1 (core ids 0 and 1 again: distinct cores).
  for (int c = 0; c < 8; ++c) writeCpu(root, c, c / 4, c % 2);
  EXPECT_EQ(physicalCores({0, 1, 2, 3, 4, 5, 6, 7}, root.string()), 4);
  EXPECT_EQ(physicalCores({0, 2}, root.string()), 1);     // one core's two threads
  EXPECT_EQ(physicalCores({0, 1}, root.string()), 2);
  EXPECT_EQ(physicalCores({0, 4}, root.string()), 2);     // same core id, other package
  EXPECT_EQ(physicalCores({0, 9, 10}, root.string()), 3); // no topology files: a core each
  EXPECT_EQ(physicalCores({}, root.string()), 0);
  fs::remove_all(root);
}

TEST(CpuTopology, ThisProcess) {
  const auto cpus = affinityCpus();
  ASSERT_FALSE(cpus.empty());
  const int cores = physicalCoresAvailable();
  EXPECT_GE(cores, 1);
  EXPECT_LE(cores, static_cast<int>(cpus.size()));
  // ctest sets OMP_NUM_THREADS: then LibTorch's own count stands; without it, the cores.
  const char* omp = std::getenv("OMP_NUM_THREADS");
  const std::string saved = omp ? omp : "";
  setenv("OMP_NUM_THREADS", "3", 1);
  EXPECT_EQ(defaultIntraOpThreads(), 0);
  unsetenv("OMP_NUM_THREADS");
  const char* mkl = std::getenv("MKL_NUM_THREADS");
  if (!mkl) {
    EXPECT_EQ(defaultIntraOpThreads(), cores);
  }
  if (omp) setenv("OMP_NUM_THREADS", saved.c_str(), 1);
}
