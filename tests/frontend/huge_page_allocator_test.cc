// HugePageAllocator (frontend/huge_page_allocator.h): large blocks 2 MiB-aligned, small ones
// from std::allocator, and a pyramid whose level-0 pixels live in such a block.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "dvio/frontend/huge_page_allocator.h"
#include "dvio/frontend/image_pyramid.h"

namespace dvio {
namespace {

constexpr std::uintptr_t kHuge = HugePageAllocator<float>::kHugePageBytes;

TEST(HugePageAllocatorTest, LargeBlocksAreHugePageAligned) {
  std::vector<float, HugePageAllocator<float>> big(kHuge / sizeof(float) + 1, 1.5f);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHuge, 0u);
  EXPECT_EQ(big.back(), 1.5f);
  big.resize(3 * kHuge / sizeof(float), 2.0f);  // reallocation keeps the values
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHuge, 0u);
  EXPECT_EQ(big.front(), 1.5f);
  EXPECT_EQ(big.back(), 2.0f);
  const std::vector<float, HugePageAllocator<float>> copy = big;
  EXPECT_EQ(copy, big);
}

TEST(HugePageAllocatorTest, SmallBlocksKeepTheOrdinaryAllocator) {
  HugePageAllocator<double> a;
  double* p = a.allocate(16);
  p[15] = 3.0;
  EXPECT_EQ(p[15], 3.0);
  a.deallocate(p, 16);
  std::vector<int, HugePageAllocator<int>> v(100, 7);
  EXPECT_EQ(v[99], 7);
}

TEST(HugePageAllocatorTest, PyramidLevelZeroOfAEurocImageIsInAHugePageBlock) {
  cv::Mat image(480, 752, CV_8UC1);
  cv::randu(image, 0, 255);
  const ImagePyramid pyramid(image, 5);
  // 752 x 480 x 12 bytes = 4.3 MB: a huge-page block; level 2 (0.27 MB) is not.
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(pyramid.level(0).data.data()) % kHuge, 0u);
  const ImagePyramid copy = pyramid;
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(copy.level(0).data.data()) % kHuge, 0u);
  for (int l = 0; l < pyramid.num_levels(); ++l) EXPECT_TRUE(copy.level(l).data == pyramid.level(l).data);
}

}  // namespace
}  // namespace dvio
