// Undistortion by a precomputed remap (DSO's Undistort::undistort, "crop" mode).
#include "dvio/frontend/undistorter.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dvio {

Undistorter::Undistorter(const CameraModel& source, const PinholeCamera& target)
    : target_(target) {
  map_x_.create(target.height(), target.width(), CV_32F);
  map_y_.create(target.height(), target.width(), CV_32F);
  int valid = 0;
  for (int y = 0; y < target.height(); ++y) {
    for (int x = 0; x < target.width(); ++x) {
      Eigen::Vector3d bearing;
      Eigen::Vector2d src(-1.0, -1.0);
      target.Unproject(Eigen::Vector2d(x, y), &bearing);
      if (!source.Project(bearing, &src) || !source.InImage(src)) src = Eigen::Vector2d(-10, -10);
      else ++valid;
      map_x_.at<float>(y, x) = static_cast<float>(src.x());
      map_y_.at<float>(y, x) = static_cast<float>(src.y());
    }
  }
  valid_fraction_ = static_cast<double>(valid) / (target.width() * target.height());

  // Tables of UndistortTables, as cv::remap's INTER_LINEAR converts a float map (OpenCV 4
  // imgwarp: X = round(x * 32) to nearest even, integer part X >> 5, fraction X & 31).
  constexpr int kTab = 32;
  weights_.resize(kTab * kTab * 4);
  for (int fy = 0; fy < kTab; ++fy) {
    for (int fx = 0; fx < kTab; ++fx) {
      const float ax = static_cast<float>(fx) * (1.0f / kTab), ay = static_cast<float>(fy) * (1.0f / kTab);
      const float wx[2] = {1.0f - ax, ax}, wy[2] = {1.0f - ay, ay};
      float* w = &weights_[static_cast<size_t>(fy * kTab + fx) * 4];
      for (int k1 = 0; k1 < 2; ++k1) {
        for (int k2 = 0; k2 < 2; ++k2) w[k1 * 2 + k2] = wy[k1] * wx[k2];
      }
    }
  }
  source_width_ = source.width();
  source_height_ = source.height();
  const size_t n = static_cast<size_t>(target.width()) * target.height();
  table_offset_.assign(n, 0);
  table_weight_.assign(n, 0);
  for (int y = 0; y < target.height(); ++y) {
    for (int x = 0; x < target.width(); ++x) {
      const size_t i = static_cast<size_t>(y) * target.width() + x;
      const int X = cvRound(map_x_.at<float>(y, x) * static_cast<float>(kTab));
      const int Y = cvRound(map_y_.at<float>(y, x) * static_cast<float>(kTab));
      const int sx = cv::saturate_cast<int16_t>(X >> 5), sy = cv::saturate_cast<int16_t>(Y >> 5);
      const auto w = static_cast<uint16_t>((Y & (kTab - 1)) * kTab + (X & (kTab - 1)));
      table_weight_[i] = w;
      if (static_cast<unsigned>(sx) < static_cast<unsigned>(source_width_ - 1) &&
          static_cast<unsigned>(sy) < static_cast<unsigned>(source_height_ - 1)) {
        table_offset_[i] = sy * source_width_ + sx;
      } else {
        border_.push_back({static_cast<int32_t>(i), sx, sy, w});
      }
    }
  }
}

cv::Mat Undistorter::UndistortTables(const cv::Mat& image) const {
  if (image.type() != CV_32FC1 || image.cols != source_width_ || image.rows != source_height_ ||
      !image.isContinuous() || source_width_ < 2 || source_height_ < 2) {
    return Undistort(image);
  }
  cv::Mat out(map_x_.rows, map_x_.cols, CV_32F);
  const float* src = image.ptr<float>(0);
  float* dst = out.ptr<float>(0);
  const int sw = source_width_;
  const size_t n = table_offset_.size();
  const int32_t* off = table_offset_.data();
  const uint16_t* wi = table_weight_.data();
  const float* wt = weights_.data();
  size_t i = 0;
#if defined(__SSE2__)
  // Four target pixels at a time: each pixel's (S00, S01, S10, S11) times its weights in one
  // register, a 4 x 4 transpose, then the same left-to-right sum for the four at once.
  for (; i + 4 <= n; i += 4) {
    __m128 m[4];
    for (int j = 0; j < 4; ++j) {
      const float* p = src + off[i + j];
      const __m128d top = _mm_load_sd(reinterpret_cast<const double*>(p));
      const __m128 v = _mm_castpd_ps(_mm_loadh_pd(top, reinterpret_cast<const double*>(p + sw)));
      m[j] = _mm_mul_ps(v, _mm_loadu_ps(wt + 4 * static_cast<size_t>(wi[i + j])));
    }
    _MM_TRANSPOSE4_PS(m[0], m[1], m[2], m[3]);
    _mm_storeu_ps(dst + i, _mm_add_ps(_mm_add_ps(_mm_add_ps(m[0], m[1]), m[2]), m[3]));
  }
#endif
  for (; i < n; ++i) {
    const float* p = src + off[i];
    const float* w = wt + 4 * static_cast<size_t>(wi[i]);
    dst[i] = p[0] * w[0] + p[1] * w[1] + p[sw] * w[2] + p[sw + 1] * w[3];
  }
  // The constant-0 border: a neighbour outside the source contributes 0 * w; a 2x2 block
  // wholly outside is 0.
  for (const BorderPixel& b : border_) {
    if (b.sx >= sw || b.sx + 1 < 0 || b.sy >= source_height_ || b.sy + 1 < 0) {
      dst[b.index] = 0.0f;
      continue;
    }
    auto at = [&](int x, int y) {
      return x >= 0 && y >= 0 && x < sw && y < source_height_ ? src[static_cast<size_t>(y) * sw + x] : 0.0f;
    };
    const float* w = wt + 4 * static_cast<size_t>(b.weight);
    dst[b.index] = at(b.sx, b.sy) * w[0] + at(b.sx + 1, b.sy) * w[1] + at(b.sx, b.sy + 1) * w[2] +
                   at(b.sx + 1, b.sy + 1) * w[3];
  }
  return out;
}

cv::Mat Undistorter::Undistort(const cv::Mat& image) const {
  cv::Mat out;
  cv::remap(image, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

PinholeCamera MakeCroppedPinhole(const CameraModel& source, int width, int height) {
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  // Half field of view tangent along x: f = cx / tan. Larger tan = wider view (smaller f).
  auto fits = [&](double tan_half) {
    const double f = cx / tan_half;
    const PinholeCamera cam(width, height, f, f, cx, cy);
    for (int i = 0; i <= 200; ++i) {
      const double s = i / 200.0;
      for (const Eigen::Vector2d& px :
           {Eigen::Vector2d(s * (width - 1), 0), Eigen::Vector2d(s * (width - 1), height - 1),
            Eigen::Vector2d(0, s * (height - 1)), Eigen::Vector2d(width - 1, s * (height - 1))}) {
        Eigen::Vector3d b;
        Eigen::Vector2d src;
        cam.Unproject(px, &b);
        if (!source.Project(b, &src) || !source.InImage(src, 1.0)) return false;
      }
    }
    return true;
  };
  double lo = 1e-3, hi = 5.0;
  if (!fits(lo)) throw std::runtime_error("MakeCroppedPinhole: source camera has no valid centre");
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (fits(mid) ? lo : hi) = mid;
  }
  const double f = cx / lo;
  return PinholeCamera(width, height, f, f, cx, cy);
}

}  // namespace dvio
