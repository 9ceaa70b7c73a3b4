// See allocator.hpp.
#include "engine/core/allocator.hpp"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace td::engine {

namespace {
// glibc accepts a fixed mmap threshold of at most half its largest heap (32 MiB on 64-bit systems).
constexpr int kMmapThreshold = 32 << 20;
// mallopt takes an int: trim only once 2 GiB lie free at the top of the heap, in effect never.
constexpr int kTrimThreshold = std::numeric_limits<int>::max();

AllocatorTuning apply() {
  AllocatorTuning t;
#if defined(__GLIBC__)
  const char* e = std::getenv("TD_MALLOC_TUNE");
  if (e && std::strcmp(e, "0") == 0) return t;
  const bool mmapOk = mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1;
  const bool trimOk = mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1;
  t.applied = mmapOk && trimOk;
  if (t.applied) {
    t.mmapThreshold = size_t(kMmapThreshold);
    t.trimThreshold = size_t(kTrimThreshold);
  }
#endif
  return t;
}

std::atomic<bool> tunedOnce{false};
AllocatorTuning tuned;  // written once, before tunedOnce is set
}  // namespace

AllocatorTuning tuneAllocator() {
  static std::once_flag once;
  std::call_once(once, [] {
    tuned = apply();
    tunedOnce = true;
  });
  return tuned;
}

std::string allocatorDescription() {
#if defined(__GLIBC__)
  if (!tunedOnce || !tuned.applied) return "glibc defaults";
  return "glibc, mmap above " + std::to_string(tuned.mmapThreshold >> 20) + " MiB, no trim";
#else
  return "not glibc";
#endif
}

}  // namespace td::engine
