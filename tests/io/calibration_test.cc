// EuRoC sensor.yaml loaders: real files and malformed YAML.
#include "dvio/io/calibration.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "dvio/io/text_parsing.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(EurocCalibration, ReadsCam0) {
  DVIO_REQUIRE_DATA(path, "euroc/calibration/cam0_sensor.yaml");
  const CameraCalibration cam = LoadEurocCameraYaml(path, "cam0");
  EXPECT_EQ(cam.width, 752);
  EXPECT_EQ(cam.height, 480);
  EXPECT_EQ(cam.intrinsics, Eigen::Vector4d(458.654, 457.296, 367.215, 248.375));
  EXPECT_EQ(cam.distortion_model, "radtan");
  ASSERT_EQ(cam.distortion.size(), 4u);
  EXPECT_EQ(cam.distortion[3], 1.76187114e-05);
  EXPECT_EQ(cam.rate_hz, 20.0);
  EXPECT_NEAR(cam.T_b_c.translation().x(), -0.0216401454975, 1e-15);
  EXPECT_NEAR(cam.T_b_c.matrix()(0, 1), -0.999880929698, 1e-11);
}

TEST(EurocCalibration, ReadsImuNoiseAndFolderName) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_01_easy_head/mav0/cam0/sensor.yaml");
  EXPECT_EQ(LoadEurocCameraYaml(path).name, "cam0");
  DVIO_REQUIRE_DATA(imu, "euroc/calibration/imu0_sensor.yaml");
  const ImuNoise noise = LoadEurocImuNoise(imu);
  EXPECT_EQ(noise.gyro_noise_density, 1.6968e-04);
  EXPECT_EQ(noise.gyro_random_walk, 1.9393e-05);
  EXPECT_EQ(noise.accel_noise_density, 2.0e-3);
  EXPECT_EQ(noise.accel_random_walk, 3.0e-3);
  EXPECT_EQ(noise.rate_hz, 200.0);
  EXPECT_LT(LoadEurocImuYaml(imu).T_b_i.Log().norm(), 1e-15);
}

const char* kCam =
    "%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
    "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
    "intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
    "distortion_model: radial-tangential\ndistortion_coefficients: [0.1, 0.2, 0.3, 0.4]\n";

TEST(EurocCalibration, MalformedYamlNamesFileAndLine) {
  testing::TempDir dir;
  EXPECT_NO_THROW(LoadEurocCameraYaml(dir.Write("ok.yaml", kCam)));
  std::string text = kCam;
  text.replace(text.find("[752, 480]"), 10, "[752, 480");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Write("syntax.yaml", text)), "syntax.yaml:", "YAML");
  text = kCam;
  text.replace(text.find("rate_hz"), 7, "rate_xx");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Write("missing.yaml", text)), "missing.yaml", "missing key 'rate_hz'");
  text = kCam;
  text.replace(text.find("458.654"), 7, "abc");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Write("nan.yaml", text)), "nan.yaml:9:", "'abc' is not a finite number");
  text = kCam;
  text.replace(text.find("0,1,0,0,"), 8, "0,2,0,0,");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Write("rot.yaml", text)), "rot.yaml:", "not a rotation");
  text = kCam;
  text.replace(text.find("0.1, 0.2, 0.3, 0.4"), 18, "0.1, 0.2");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Write("dist.yaml", text)), "dist.yaml:", "has 2 values");
  DVIO_EXPECT_THROW_WITH(LoadEurocCameraYaml(dir.Path("none.yaml")), "none.yaml", "cannot open");
}

}  // namespace
}  // namespace dvio
