// libFuzzer target: the YAML calibration loaders (io/calibration.h, io/rig_calibration.h):
// EuRoC camera and IMU sensor.yaml, Kalibr camchain (alone, and with the same text as its
// imu.yaml). Accepted output: finite intrinsics with positive focal lengths, positive
// resolution, finite unit-rotation extrinsics.
#include <sstream>

#include "dvio/io/rig_calibration.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

void CheckCamera(const dvio::CameraCalibration& c) {
  dvio::fuzz::Require(c.intrinsics.allFinite() && c.intrinsics[0] > 0 && c.intrinsics[1] > 0, "intrinsics");
  dvio::fuzz::Require(c.width >= 1 && c.height >= 1, "resolution");
  dvio::fuzz::Require(dvio::fuzz::FinitePose(c.T_b_c), "T_b_c");
  for (double d : c.distortion) dvio::fuzz::Require(std::isfinite(d), "finite distortion");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    CheckCamera(dvio::LoadEurocCameraYaml(in, "cam0/sensor.yaml", "cam0"));
  });
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    const dvio::ImuCalibration imu = dvio::LoadEurocImuYaml(in, "imu0/sensor.yaml", "imu0");
    dvio::fuzz::Require(imu.noise.rate_hz > 0 && std::isfinite(imu.noise.rate_hz), "IMU rate");
    dvio::fuzz::Require(dvio::fuzz::FinitePose(imu.T_b_i), "T_b_i");
  });
  dvio::fuzz::Try([&] {
    std::istringstream camchain(text);
    for (const auto& c : dvio::LoadRigFromKalibr(camchain, "camchain.yaml", nullptr, "").cameras) CheckCamera(c);
  });
  dvio::fuzz::Try([&] {
    std::istringstream camchain(text), imu(text);
    const dvio::RigCalibration rig = dvio::LoadRigFromKalibr(camchain, "camchain.yaml", &imu, "imu.yaml");
    for (const auto& c : rig.cameras) CheckCamera(c);
  });
  return 0;
}
