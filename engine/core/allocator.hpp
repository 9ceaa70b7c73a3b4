// glibc malloc tuning for the engine's large, short-lived tensors. By default glibc serves blocks above
// a threshold with mmap and hands them back with munmap on free (the threshold rises with what is freed,
// up to 32 MiB), and trims the heap's top once 128 KiB or more is free there. A `paper` forward allocates
// and frees hundreds of megabytes of activations, so every run faulted in fresh zeroed pages: the
// encoder took 420-960 ms from run to run (half of it in the kernel) instead of 320-370 ms.
// tuneAllocator() fixes the mmap threshold at its maximum and stops the trimming, so freed activations
// stay in the heap and the next forward reuses them. The cost is that the process keeps its peak heap.
#pragma once

#include <cstddef>
#include <string>

namespace td::engine {

struct AllocatorTuning {
  bool applied = false;       // false: not glibc, or TD_MALLOC_TUNE=0
  size_t mmapThreshold = 0;   // bytes; blocks above it are still mmapped
  size_t trimThreshold = 0;   // bytes
};

// Applies the tuning once per process (idempotent; later calls return the first result). The trajdiff
// binary and the benchmarks call it first thing; TD_MALLOC_TUNE=0 keeps glibc's defaults.
AllocatorTuning tuneAllocator();

// For reports: "glibc, mmap above 32 MiB, no trim" once tuneAllocator() has applied it, "glibc
// defaults" otherwise, or "not glibc". Changes nothing itself.
std::string allocatorDescription();

}  // namespace td::engine
