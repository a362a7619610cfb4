// Photometric correction then undistortion (see image_preprocessor.h).
#include "dvio/frontend/image_preprocessor.h"

#include <stdexcept>
#include <string>

namespace dvio {

ImagePreprocessor::ImagePreprocessor(const CameraModel& source, int w, int h,
                                     const PhotometricCalibration& photometric)
    : source_(source.Clone()), photometric_(photometric), undistorter_(source, MakeCroppedPinhole(source, w, h)) {}

cv::Mat ImagePreprocessor::Process(const cv::Mat& raw) const {
  if (raw.type() != CV_8UC1 || raw.cols != source_->width() || raw.rows != source_->height()) {
    throw std::invalid_argument("ImagePreprocessor: expected an 8-bit grey " + std::to_string(source_->width()) +
                                "x" + std::to_string(source_->height()) + " image, got " +
                                std::to_string(raw.cols) + "x" + std::to_string(raw.rows) + " with " +
                                std::to_string(raw.channels()) + " channel(s)");
  }
  return undistorter_.Undistort(photometric_.Apply(raw));
}

}  // namespace dvio
