// Image pyramid with intensity gradients (DSO, Engel et al. TPAMI 2018, sec. III-A and the
// coarse-to-fine scheme of eq. 12-13 in PAPER.md).
//
// Level 0 is the input image (float intensities, photometrically corrected when a
// calibration is given). Level l+1 averages 2x2 blocks of level l, so a pixel centre
// u_l maps to u_{l+1} = (u_l + 0.5) / 2 - 0.5. Gradients are central differences
// (zero on the one-pixel border). Each pixel stores (I, dI/dx, dI/dy) contiguously so that
// the tracker's bilinear lookups touch one cache line.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "dvio/frontend/huge_page_allocator.h"

namespace dvio {

struct PyramidLevel {
  int width = 0;
  int height = 0;
  // (I, dI/dx, dI/dy) per pixel, row major (2 MiB-aligned huge-page blocks when large).
  std::vector<Eigen::Vector3f, HugePageAllocator<Eigen::Vector3f>> data;
  // |grad I|^2 per pixel.
  std::vector<float> grad_sq;

  const Eigen::Vector3f& At(int x, int y) const { return data[y * width + x]; }
  // Bilinear interpolation of (I, dI/dx, dI/dy) at (x, y); the caller ensures
  // 0 <= x < width - 1 and 0 <= y < height - 1.
  Eigen::Vector3f Interpolate(float x, float y) const {
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const Eigen::Vector3f* p = &data[iy * width + ix];
    return (1 - dx) * (1 - dy) * p[0] + dx * (1 - dy) * p[1] + (1 - dx) * dy * p[width] +
           dx * dy * p[width + 1];
  }
  // Bilinear intensity only (the same operations as Interpolate's first component, so the
  // same bits, without the gradient channels).
  float InterpolateIntensity(float x, float y) const {
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const Eigen::Vector3f* p = &data[iy * width + ix];
    return (1 - dx) * (1 - dy) * p[0][0] + dx * (1 - dy) * p[1][0] + (1 - dx) * dy * p[width][0] +
           dx * dy * p[width + 1][0];
  }
  // True when bilinear interpolation at (x, y) with a margin of `border` pixels is valid.
  bool Inside(float x, float y, float border) const {
    return x >= border && y >= border && x < width - 1 - border && y < height - 1 - border;
  }
};

class ImagePyramid {
 public:
  // Buffers of Build kept by a caller that builds pyramid after pyramid (the planar
  // intensities of the level being made, the float copy of an 8-bit image).
  struct BuildScratch {
    std::vector<float> planar, next_planar;
    cv::Mat converted;
  };

  ImagePyramid() = default;
  // image: CV_8UC1 or CV_32FC1 (converted to float). num_levels >= 1; levels stop early
  // when a side would fall below 8 pixels.
  ImagePyramid(const cv::Mat& image, int num_levels);
  // The same pyramid built into this object's storage (its levels' vectors are reused:
  // rebuilding at the same image size allocates nothing once `scratch` has grown too).
  // Throws std::invalid_argument as the constructor (the pyramid is then left unchanged).
  void Build(const cv::Mat& image, int num_levels, BuildScratch* scratch);

  int num_levels() const { return static_cast<int>(levels_.size()); }
  const PyramidLevel& level(int l) const { return levels_[l]; }
  // Level l intensities as a CV_32FC1 image (a copy, for debugging and writing).
  cv::Mat IntensityImage(int l) const;
  // The same into *out (its buffer reused when it already has that size and type).
  void IntensityImageTo(int l, cv::Mat* out) const;

 private:
  std::vector<PyramidLevel> levels_;
};

}  // namespace dvio
