// CameraCalibration -> CameraModel (see camera_from_calibration.h).
#include "dvio/camera/camera_from_calibration.h"

#include <stdexcept>

namespace dvio {

std::unique_ptr<CameraModel> MakeCameraModel(const CameraCalibration& c) {
  const std::string where = "camera '" + c.name + "'";
  if (c.camera_model != "pinhole") {
    throw std::invalid_argument(where + ": projection model '" + c.camera_model + "' is not supported (pinhole only)");
  }
  const std::string d = CanonicalDistortionModel(c.distortion_model);
  const Eigen::Vector4d& k = c.intrinsics;
  if (d == "none") return std::make_unique<PinholeCamera>(c.width, c.height, k[0], k[1], k[2], k[3]);
  if (d == "radtan") {
    if (c.distortion.size() < 4 || c.distortion.size() > 5 || (c.distortion.size() == 5 && c.distortion[4] != 0.0)) {
      throw std::invalid_argument(where + ": radtan needs k1 k2 p1 p2 (k3 must be 0)");
    }
    return std::make_unique<PinholeRadtanCamera>(c.width, c.height, k[0], k[1], k[2], k[3], c.distortion[0],
                                                 c.distortion[1], c.distortion[2], c.distortion[3]);
  }
  if (d == "equidistant") {
    if (c.distortion.size() != 4) throw std::invalid_argument(where + ": equidistant needs k1..k4");
    return std::make_unique<KannalaBrandtCamera>(c.width, c.height, k[0], k[1], k[2], k[3], c.distortion[0],
                                                 c.distortion[1], c.distortion[2], c.distortion[3]);
  }
  throw std::invalid_argument(where + ": distortion model '" + c.distortion_model + "' is not supported");
}

}  // namespace dvio
