// Undistortion by a precomputed remap (DSO's Undistort::undistort, "crop" mode).
#include "dvio/frontend/undistorter.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>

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
