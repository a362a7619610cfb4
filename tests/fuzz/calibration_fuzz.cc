// libFuzzer target: the YAML calibration loaders (io/calibration.h, io/rig_calibration.h):
// EuRoC camera and IMU sensor.yaml, Kalibr camchain (alone, and with the same text as its
// imu.yaml). Accepted output: finite intrinsics with positive focal lengths, positive
// resolution, finite unit-rotation extrinsics, a finite positive IMU rate and non-negative
// finite noise densities.
//
// The text is parsed once (LoadYamlText, what every stream and file overload of these
// loaders calls first) and the four interpreters read the same root; they only read it
// (const access). Parsing it once per loader, five times per input, spent two thirds of the
// time in yaml-cpp: 1,333 executions/s before, see docs/DESIGN.md for after.
#include "dvio/io/rig_calibration.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

void CheckCamera(const dvio::CameraCalibration& c) {
  dvio::fuzz::Require(c.intrinsics.allFinite() && c.intrinsics[0] > 0 && c.intrinsics[1] > 0, "intrinsics");
  dvio::fuzz::Require(c.width >= 1 && c.height >= 1, "resolution");
  dvio::fuzz::Require(dvio::fuzz::FinitePose(c.T_b_c), "T_b_c");
  for (double d : c.distortion) dvio::fuzz::Require(std::isfinite(d), "finite distortion");
}

void CheckImu(const dvio::ImuCalibration& imu) {
  const dvio::ImuNoise& n = imu.noise;
  dvio::fuzz::Require(n.rate_hz > 0 && std::isfinite(n.rate_hz), "IMU rate");
  for (double d : {n.gyro_noise_density, n.gyro_random_walk, n.accel_noise_density, n.accel_random_walk}) {
    dvio::fuzz::Require(d >= 0 && std::isfinite(d), "IMU noise");
  }
  dvio::fuzz::Require(dvio::fuzz::FinitePose(imu.T_b_i), "T_b_i");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  YAML::Node root;
  try {
    root = dvio::LoadYamlText(dvio::fuzz::Text(data, size), "calib.yaml");
  } catch (const std::exception&) {
    return 0;  // a syntax error or not a map: every loader rejects it the same way
  }
  dvio::fuzz::Try([&] { CheckCamera(dvio::CameraFromYaml(root, "cam0/sensor.yaml", "cam0")); });
  dvio::fuzz::Try([&] { CheckImu(dvio::ImuFromYaml(root, "imu0/sensor.yaml", "imu0")); });
  dvio::fuzz::Try([&] {
    for (const auto& c : dvio::KalibrFromYaml(root, "camchain.yaml", nullptr, "").cameras) CheckCamera(c);
  });
  dvio::fuzz::Try([&] {
    const dvio::RigCalibration rig = dvio::KalibrFromYaml(root, "camchain.yaml", &root, "imu.yaml");
    for (const auto& c : rig.cameras) CheckCamera(c);
    dvio::fuzz::Require(rig.imu.has_value(), "Kalibr IMU");
    CheckImu(*rig.imu);
  });
  return 0;
}
