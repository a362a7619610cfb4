// Raw camera image -> what the tracker sees: photometric correction I' = G^-1(I) / V on the
// distorted image (DSO order: the vignette is defined on the sensor), then undistortion to
// the pinhole target (undistorter.h).
#pragma once

#include <memory>
#include <opencv2/core.hpp>

#include "dvio/camera/camera_model.h"
#include "dvio/frontend/photometric_calibration.h"
#include "dvio/frontend/undistorter.h"

namespace dvio {

class ImagePreprocessor {
 public:
  // target_width/height: size of the undistorted pinhole image ("crop" focal length).
  ImagePreprocessor(const CameraModel& source, int target_width, int target_height,
                    const PhotometricCalibration& photometric = {});

  const PinholeCamera& target() const { return undistorter_.target(); }
  // CV_8UC1 of the source size -> CV_32FC1 of the target size. Throws
  // std::invalid_argument for another type or size.
  cv::Mat Process(const cv::Mat& raw) const;

 private:
  std::unique_ptr<CameraModel> source_;
  PhotometricCalibration photometric_;
  Undistorter undistorter_;
};

}  // namespace dvio
