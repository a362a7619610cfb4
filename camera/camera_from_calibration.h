// Camera models from io's CameraCalibration (EuRoC sensor.yaml, Kalibr, DSO, URDF rigs all
// load into that one struct).
#pragma once

#include <memory>

#include "dvio/camera/camera_model.h"
#include "dvio/io/calibration.h"

namespace dvio {

// "pinhole" + distortion "none" -> PinholeCamera; "radtan" (k1 k2 p1 p2, optional k3 that
// must be 0) -> PinholeRadtanCamera; "equidistant" (k1..k4) -> KannalaBrandtCamera. Throws
// std::invalid_argument naming the camera and the unsupported model.
std::unique_ptr<CameraModel> MakeCameraModel(const CameraCalibration& calibration);

}  // namespace dvio
