// Raw camera image -> what the tracker sees: photometric correction I' = G^-1(I) / V on the
// distorted image (DSO order: the vignette is defined on the sensor), then undistortion to
// the pinhole target (undistorter.h).
//
// Two kernels (ImagePreprocessorOptions::kernel), both bilinear on the corrected image:
//   fused  one pass G^-1(I) * (1 / V) over the source into a float image, then the
//          undistortion with per-target-pixel source offsets and exact float fractions
//          precomputed at construction (no per-frame map conversion);
//   opencv (default) the original: PhotometricCalibration::Apply, then cv::remap with the float
//          maps (which OpenCV quantizes to 1/32 pixel: INTER_TAB_SIZE).
// opencv stays the default: on the ten EuRoC-replay segments with fused, MH_02_s80's
// monocular start came out wrong (rmse 7.8 against 3.9), vo lost tracking once and vio
// aligned only after 24 s (completion 0.40, before 0.998); opencv: 0.0112 m, no loss. The
// fused kernel is 0.8 ms per frame faster; it waits for a more robust initializer (issue 13).
// They differ by that quantization (the fused one is the exact bilinear value; measured on
// EuRoC-replay frames: docs/DESIGN.md "Preprocessing") and by the reciprocal vignette (1 ulp).
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "dvio/camera/camera_model.h"
#include "dvio/config/options.h"
#include "dvio/frontend/photometric_calibration.h"
#include "dvio/frontend/undistorter.h"

namespace dvio {

enum class PreprocessKernel { kFused, kOpenCv };

struct ImagePreprocessorOptions {
  PreprocessKernel kernel = PreprocessKernel::kOpenCv;
  // opencv kernel: the undistortion by Undistorter::UndistortTables (cv::remap's bits from
  // tables built once, issue 14) instead of cv::remap itself (false). The same output.
  bool remap_tables = true;
  // opencv kernel: the vignette division 8 pixels per AVX2 division where the CPU has AVX2
  // (PhotometricCalibration::Apply's avx2; false: 4 per SSE division). The same output.
  bool avx2_vignette = true;

  template <typename V>
  void VisitFields(V& v) {
    v("kernel", kernel, "",
      "fused = one correction pass + exact bilinear undistortion, opencv = Apply + cv::remap (original, default)",
      opt::Names<PreprocessKernel>{{{"fused", PreprocessKernel::kFused}, {"opencv", PreprocessKernel::kOpenCv}}});
    v("remap_tables", remap_tables, "",
      "opencv kernel: cv::remap's bits from tables built once (false: cv::remap itself; same output)");
    v("avx2_vignette", avx2_vignette, "", "opencv kernel: the vignette division by AVX2 where available (same output)");
  }
};

class ImagePreprocessor {
 public:
  // target_width/height: size of the undistorted pinhole image ("crop" focal length).
  ImagePreprocessor(const CameraModel& source, int target_width, int target_height,
                    const PhotometricCalibration& photometric = {}, const ImagePreprocessorOptions& options = {});

  const PinholeCamera& target() const { return undistorter_.target(); }
  // CV_8UC1 of the source size -> CV_32FC1 of the target size. Throws
  // std::invalid_argument for another type or size.
  cv::Mat Process(const cv::Mat& raw) const;

 private:
  cv::Mat ProcessFused(const cv::Mat& raw) const;

  std::unique_ptr<CameraModel> source_;
  PhotometricCalibration photometric_;
  ImagePreprocessorOptions options_;
  Undistorter undistorter_;
  // Fused kernel tables. Per target pixel (row-major): the source offset of the top-left
  // bilinear neighbour and the fractions; pixels whose 2x2 neighbourhood leaves the source
  // (OpenCV's constant-0 border) are listed in `edge_` and sampled one by one.
  std::vector<int32_t> offset_;
  std::vector<float> fraction_;  // fx, fy interleaved
  std::vector<int32_t> edge_;    // target pixel indices
  cv::Mat inverse_vignette_;     // CV_32FC1 1 / V of the source size, empty without a vignette
  bool identity_response_ = true;
  bool vignette_mismatch_ = false;
};

}  // namespace dvio
