// Undistortion of a distorted camera image to an ideal pinhole target by a precomputed
// map (cv::remap, bilinear), as DSO's Undistort class does before tracking.
//
// For each target pixel u_t the map stores pi_src(pi_tgt^-1(u_t)). MakeCroppedPinhole picks
// the target focal length so that every target pixel maps inside the source image
// (DSO's "crop" mode): no black borders.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "dvio/camera/camera_model.h"

namespace dvio {

class Undistorter {
 public:
  Undistorter(const CameraModel& source, const PinholeCamera& target);

  const PinholeCamera& target() const { return target_; }
  // CV_8UC1 or CV_32FC1 in, same type out (target size); pixels mapping outside the
  // source get 0.
  cv::Mat Undistort(const cv::Mat& image) const;
  // Undistort of a CV_32FC1 image of the source size with the same bits as cv::remap's
  // (OpenCV 4: the map rounded to 1/32 pixel, INTER_TAB_SIZE; the weight table's products
  // of multiples of 1/32, exact in float; w00 S00 + w01 S01 + w10 S10 + w11 S11 summed in that
  // order; the constant-0 border), by a loop over tables built once here instead of
  // OpenCV's per-call map conversion. Another type or size: cv::remap (Undistort).
  cv::Mat UndistortTables(const cv::Mat& image) const;
  // Source pixel for a target pixel (map lookup at integer pixels).
  const cv::Mat& map_x() const { return map_x_; }
  const cv::Mat& map_y() const { return map_y_; }
  // Fraction of target pixels whose source pixel is inside the source image.
  double valid_fraction() const { return valid_fraction_; }

 private:
  PinholeCamera target_;
  cv::Mat map_x_, map_y_;  // CV_32FC1
  double valid_fraction_ = 0.0;
  // UndistortTables: per target pixel (row major) the source offset of the top-left
  // neighbour and the weight-table row (fy32 * 32 + fx32); pixels whose 2x2 neighbourhood is
  // not inside the source are listed in border_ with their neighbour coordinates.
  int source_width_ = 0, source_height_ = 0;
  std::vector<int32_t> table_offset_;
  std::vector<uint16_t> table_weight_;
  struct BorderPixel {
    int32_t index;   // target pixel
    int32_t sx, sy;  // top-left neighbour in the source (may be outside)
    uint16_t weight;
  };
  std::vector<BorderPixel> border_;
  std::vector<float> weights_;  // 32 x 32 rows of 4 (w00, w01, w10, w11)
};

// Pinhole target of the given size, principal point at the image centre, with the focal length
// (fx = fy) scaled so that all target border pixels map inside the source image
// (bisection on the field of view). Throws std::runtime_error if no such scale is found.
PinholeCamera MakeCroppedPinhole(const CameraModel& source, int width, int height);

}  // namespace dvio
