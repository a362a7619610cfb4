// Undistortion of a distorted camera image to an ideal pinhole target by a precomputed
// map (cv::remap, bilinear), as DSO's Undistort class does before tracking.
//
// For each target pixel u_t the map stores pi_src(pi_tgt^-1(u_t)). MakeCroppedPinhole picks
// the target focal length so that every target pixel maps inside the source image
// (DSO's "crop" mode): no black borders.
#pragma once

#include <opencv2/core.hpp>

#include "dvio/camera/camera_model.h"

namespace dvio {

class Undistorter {
 public:
  Undistorter(const CameraModel& source, const PinholeCamera& target);

  const PinholeCamera& target() const { return target_; }
  // CV_8UC1 or CV_32FC1 in, same type out (target size); pixels mapping outside the
  // source get 0.
  cv::Mat Undistort(const cv::Mat& image) const;
  // Source pixel for a target pixel (map lookup at integer pixels).
  const cv::Mat& map_x() const { return map_x_; }
  const cv::Mat& map_y() const { return map_y_; }
  // Fraction of target pixels whose source pixel is inside the source image.
  double valid_fraction() const { return valid_fraction_; }

 private:
  PinholeCamera target_;
  cv::Mat map_x_, map_y_;  // CV_32FC1
  double valid_fraction_ = 0.0;
};

// Pinhole target of the given size, principal point at the image centre, with the focal length
// (fx = fy) scaled so that all target border pixels map inside the source image
// (bisection on the field of view). Throws std::runtime_error if no such scale is found.
PinholeCamera MakeCroppedPinhole(const CameraModel& source, int width, int height);

}  // namespace dvio
