// SystemOptions::retain_freed_memory's policy (vio/runner.h RetainFreedMemory).
#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdlib>

#include "dvio/vio/runner.h"

namespace dvio {
namespace {

TEST(RetainFreedMemoryTest, LargeBlocksComeFromTheHeapAndStayThere) {
#if defined(__GLIBC__)
  ASSERT_TRUE(RetainFreedMemory());
  // 8 MiB: above glibc's default mmap threshold (128 KiB; its dynamic rise starts only after
  // a large free), below the policy's 32 MiB: with the policy the block is heap memory.
  const size_t mmapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(8 << 20);
  ASSERT_NE(block, nullptr);
  static_cast<volatile char*>(block)[0] = 1;
  const size_t mmapped_during = mallinfo2().hblkhd;
  const size_t arena_during = mallinfo2().arena;
  std::free(block);
  EXPECT_EQ(mmapped_during, mmapped_before) << "the block got its own mmap";
  // Freed, it stays with the heap (the trim threshold is 1 GiB): the arena does not shrink.
  EXPECT_EQ(mallinfo2().arena, arena_during);
#else
  EXPECT_FALSE(RetainFreedMemory());
#endif
}

}  // namespace
}  // namespace dvio
