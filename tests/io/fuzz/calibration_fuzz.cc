// libFuzzer target: the YAML calibration loaders (EuRoC camera/IMU sensor.yaml, Kalibr
// camchain + imu.yaml) and the DSO camera.txt / pcalib parsers (io/rig_calibration.h).
#include "dvio/io/rig_calibration.h"
#include "tests/io/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::WriteInput(data, size, ".yaml");
  try {
    dvio::LoadEurocCameraYaml(path, "cam0");
  } catch (const std::exception&) {
  }
  try {
    dvio::LoadEurocImuYaml(path, "imu0");
  } catch (const std::exception&) {
  }
  try {
    dvio::LoadRigFromKalibr(path, path);
  } catch (const std::exception&) {
  }
  try {
    dvio::LoadDsoCameraFile(path);
  } catch (const std::exception&) {
  }
  try {
    dvio::LoadDsoPhotometricResponse(path);
  } catch (const std::exception&) {
  }
  return 0;
}
