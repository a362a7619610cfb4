// Reference calibrations, for a run or a test that has no calibration file: EuRoC's cam0
// (its sensor.yaml: 752x480 radtan, and T_BS, camera in body = IMU) and a TUM-VI-like
// fisheye. They are the published values, written once here; tests/camera checks them
// against ../shared/data's EuRoC cam0 sensor.yaml loaded through io/ (to 1e-12), so the
// embedded default and the file cannot drift apart. With a sensor.yaml, load it
// (io/calibration.h + camera_from_calibration.h) instead.
#pragma once

#include <memory>

#include "dvio/camera/camera_model.h"
#include "dvio/graph/se3.h"

namespace dvio {

// EuRoC cam0 (sensor.yaml intrinsics, radtan distortion), optionally downscaled by an
// integer factor (for fast tests); and EuRoC's cam0 T_BS (T_b_c, body = IMU).
std::unique_ptr<CameraModel> MakeEuRoCCam0(int downscale = 1);
SE3 EuRoCCam0ToBody();
// A TUM-VI-like equidistant (Kannala-Brandt) fisheye: TUM-VI cam0's 512x512 calibration
// (fx ~ 191 px, k1..k4 of its Kalibr camchain; ~190 deg across the image diagonal),
// optionally resized to width x height (focal length and centre scaled with the width),
// and the camera-in-body transform the sequence writer uses for it (EuRoC's cam0 T_BS, so
// the rig geometry matches the EuRoC-replay sequences).
std::unique_ptr<CameraModel> MakeTumViLikeCam0(int width = 512, int height = 512);

}  // namespace dvio
