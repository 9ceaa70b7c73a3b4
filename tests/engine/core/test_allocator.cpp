// tuneAllocator(): blocks up to 32 MiB come from the heap (and stay there when freed) instead of fresh
// mmapped pages; larger ones are still mmapped. Measured with glibc's own accounting (mallinfo2).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "engine/core/allocator.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

using namespace td::engine;

namespace {
// Let the block escape, so the compiler cannot drop the malloc/free pair.
void* escape(void* p) {
  asm volatile("" : : "g"(p) : "memory");
  return p;
}
}  // namespace

TEST(Allocator, LargeBlocksComeFromTheHeapAfterTuning) {
#if !defined(__GLIBC__)
  GTEST_SKIP() << "not glibc";
#else
  const auto t = tuneAllocator();
  ASSERT_TRUE(t.applied) << "TD_MALLOC_TUNE=0 in the environment?";
  EXPECT_EQ(t.mmapThreshold, size_t(32) << 20);
  EXPECT_EQ(tuneAllocator().mmapThreshold, t.mmapThreshold);  // idempotent
  EXPECT_EQ(allocatorDescription(), "glibc, mmap above 32 MiB, no trim");
  auto mmapped = [] { return mallinfo2().hblkhd; };  // bytes in mmapped blocks
  // 16 MiB (a `paper` stem activation): from the heap; with glibc's defaults the first one is mmapped.
  const size_t before = mmapped();
  void* a = escape(std::malloc(size_t(16) << 20));
  ASSERT_NE(a, nullptr);
  std::memset(a, 1, size_t(16) << 20);
  EXPECT_EQ(mmapped(), before);
  // Freed, it stays in the heap: the heap's free bytes grow instead of the memory going back.
  const size_t freeBefore = mallinfo2().fordblks;
  std::free(a);
  EXPECT_GE(mallinfo2().fordblks, freeBefore + (size_t(16) << 20));
  // 64 MiB: above the threshold, still mmapped (so the measurement above can tell the two apart).
  void* b = escape(std::malloc(size_t(64) << 20));
  ASSERT_NE(b, nullptr);
  EXPECT_GE(mmapped(), before + (size_t(64) << 20));
  std::free(b);
  EXPECT_EQ(mmapped(), before);
#endif
}
