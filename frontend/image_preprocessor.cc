// Photometric correction then undistortion (see image_preprocessor.h).
#include "dvio/frontend/image_preprocessor.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dvio {
namespace {

// Bilinear value at (sx, sy) of a float image with 0 outside (cv::BORDER_CONSTANT, 0).
float SampleWithZeroBorder(const cv::Mat& img, float sx, float sy) {
  const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
  const float fx = sx - static_cast<float>(x0), fy = sy - static_cast<float>(y0);
  auto at = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < img.cols && y < img.rows ? img.at<float>(y, x) : 0.0f;
  };
  const float top = at(x0, y0) + fx * (at(x0 + 1, y0) - at(x0, y0));
  const float bottom = at(x0, y0 + 1) + fx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
  return top + fy * (bottom - top);
}

}  // namespace

ImagePreprocessor::ImagePreprocessor(const CameraModel& source, int w, int h,
                                     const PhotometricCalibration& photometric,
                                     const ImagePreprocessorOptions& options)
    : source_(source.Clone()),
      photometric_(photometric),
      options_(options),
      undistorter_(source, MakeCroppedPinhole(source, w, h)) {
  if (options_.kernel != PreprocessKernel::kFused) return;
  const int sw = source_->width(), sh = source_->height();
  const cv::Mat& mx = undistorter_.map_x();
  const cv::Mat& my = undistorter_.map_y();
  const size_t n = static_cast<size_t>(mx.rows) * mx.cols;
  offset_.assign(n, 0);
  fraction_.assign(2 * n, 0.0f);
  for (int y = 0; y < mx.rows; ++y) {
    for (int x = 0; x < mx.cols; ++x) {
      const size_t i = static_cast<size_t>(y) * mx.cols + x;
      const float sx = mx.at<float>(y, x), sy = my.at<float>(y, x);
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= sw || y0 + 1 >= sh) {
        edge_.push_back(static_cast<int32_t>(i));
        continue;
      }
      offset_[i] = y0 * sw + x0;
      fraction_[2 * i] = sx - static_cast<float>(x0);
      fraction_[2 * i + 1] = sy - static_cast<float>(y0);
    }
  }
  const cv::Mat& v = photometric_.vignette();
  if (!v.empty()) {
    // Another size: Process reports it through Apply, as the original kernel does.
    if (v.cols == sw && v.rows == sh) inverse_vignette_ = 1.0f / v;
    vignette_mismatch_ = inverse_vignette_.empty();
  }
  const std::array<float, 256>& g = photometric_.inverse_response();
  for (int k = 0; k < 256; ++k) identity_response_ &= g[k] == static_cast<float>(k);
}

cv::Mat ImagePreprocessor::Process(const cv::Mat& raw) const {
  if (raw.type() != CV_8UC1 || raw.cols != source_->width() || raw.rows != source_->height()) {
    throw std::invalid_argument("ImagePreprocessor: expected an 8-bit grey " + std::to_string(source_->width()) +
                                "x" + std::to_string(source_->height()) + " image, got " +
                                std::to_string(raw.cols) + "x" + std::to_string(raw.rows) + " with " +
                                std::to_string(raw.channels()) + " channel(s)");
  }
  if (options_.kernel == PreprocessKernel::kFused) return ProcessFused(raw);
  if (options_.remap_tables) return undistorter_.UndistortTables(photometric_.Apply(raw, options_.avx2_vignette));
  return undistorter_.Undistort(photometric_.Apply(raw, options_.avx2_vignette));
}

cv::Mat ImagePreprocessor::ProcessFused(const cv::Mat& raw) const {
  if (vignette_mismatch_) photometric_.Apply(raw);  // throws its message
  // Pass 1: the corrected energy G^-1(I) / V on the source grid (continuous rows).
  const int sw = raw.cols, sh = raw.rows;
  cv::Mat corrected(sh, sw, CV_32F);
  const std::array<float, 256>& g = photometric_.inverse_response();
  for (int y = 0; y < sh; ++y) {
    const uint8_t* in = raw.ptr<uint8_t>(y);
    float* out = corrected.ptr<float>(y);
    if (inverse_vignette_.empty()) {
      for (int x = 0; x < sw; ++x) out[x] = g[in[x]];
    } else if (identity_response_) {  // no table lookup: vectorizes
      const float* iv = inverse_vignette_.ptr<float>(y);
      for (int x = 0; x < sw; ++x) out[x] = static_cast<float>(in[x]) * iv[x];
    } else {
      const float* iv = inverse_vignette_.ptr<float>(y);
      for (int x = 0; x < sw; ++x) out[x] = g[in[x]] * iv[x];
    }
  }
  // Pass 2: bilinear undistortion through the precomputed offsets and fractions.
  const cv::Mat& mx = undistorter_.map_x();
  cv::Mat result(mx.rows, mx.cols, CV_32F);
  const float* src = corrected.ptr<float>(0);
  float* dst = result.ptr<float>(0);
  const size_t n = offset_.size();
  const int32_t* off = offset_.data();
  const float* frac = fraction_.data();
  for (size_t i = 0; i < n; ++i) {
    const float* p = src + off[i];
    const float fx = frac[2 * i], fy = frac[2 * i + 1];
    const float top = p[0] + fx * (p[1] - p[0]);
    const float bottom = p[sw] + fx * (p[sw + 1] - p[sw]);
    dst[i] = top + fy * (bottom - top);
  }
  const cv::Mat& my = undistorter_.map_y();
  for (const int32_t i : edge_) {
    dst[i] = SampleWithZeroBorder(corrected, mx.ptr<float>(0)[i], my.ptr<float>(0)[i]);
  }
  return result;
}

}  // namespace dvio
