// YAML options round trip and bad-input errors (frontend/vo_options_yaml.h); camera from
// io's CameraCalibration (camera/camera_from_calibration.h).
#include "dvio/frontend/vo_options_yaml.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dvio/camera/camera_from_calibration.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

// Files in a directory unique to this process (ctest -j runs tests side by side).
std::string WriteTemp(const std::string& name, const std::string& text) {
  static const testing::TempDir dir;
  return dir.Write(name, text);
}

TEST(VoOptionsYamlTest, RoundTripAndOverrides) {
  VisualOdometryOptions o;
  o.tracker.huber_threshold = 5.5;
  o.selector.target_points = 1234;
  o.tracker.max_iterations = {1, 2, 3};
  o.health.max_energy_ratio = 7.5;
  o.health.scale_window_keyframes = 4;
  const std::string y = VisualOdometryOptionsToYaml(o);
  VisualOdometryOptions back;
  ApplyVisualOdometryOptions(YAML::Load(y), "mem", &back);
  EXPECT_EQ(back.selector.target_points, 1234);
  EXPECT_DOUBLE_EQ(back.tracker.huber_threshold, 5.5);
  EXPECT_EQ(back.tracker.max_iterations, std::vector<int>({1, 2, 3}));
  EXPECT_DOUBLE_EQ(back.health.max_energy_ratio, 7.5);
  EXPECT_EQ(back.health.scale_window_keyframes, 4);
  const std::string path = WriteTemp("dvio_vo_opts.yaml", "keyframes:\n  max_interval_s: 0.25\n");
  EXPECT_DOUBLE_EQ(LoadVisualOdometryOptions(path).keyframes.max_interval_s, 0.25);
  EXPECT_EQ(LoadVisualOdometryOptions(path).window_keyframes, VisualOdometryOptions().window_keyframes);
}

TEST(VoOptionsYamlTest, BadInputNamesFileLineKey) {
  const std::string bad_key = WriteTemp("dvio_vo_bad1.yaml", "tracker:\n  huber: 3\n");
  try {
    LoadVisualOdometryOptions(bad_key);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("dvio_vo_bad1.yaml:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("tracker.huber"), std::string::npos) << e.what();
  }
  const std::string bad_type = WriteTemp("dvio_vo_bad2.yaml", "vo:\n  pyramid_levels: many\n");
  EXPECT_THROW(LoadVisualOdometryOptions(bad_type), std::runtime_error);
  const std::string bad_section = WriteTemp("dvio_vo_bad3.yaml", "backend:\n  x: 1\n");
  EXPECT_THROW(LoadVisualOdometryOptions(bad_section), std::runtime_error);
  EXPECT_THROW(LoadVisualOdometryOptions("/nonexistent/opts.yaml"), std::runtime_error);
}

TEST(CameraFromCalibrationTest, EurocCam0) {
  DVIO_REQUIRE_DATA(path, "euroc/calibration/cam0_sensor.yaml");
  const CameraCalibration calib = LoadEurocCameraYaml(path, "cam0");
  const auto cam = MakeCameraModel(calib);
  EXPECT_EQ(cam->Name(), "pinhole-radtan");
  EXPECT_EQ(cam->width(), 752);
  EXPECT_NEAR(cam->Parameters()[4], -0.28340811, 1e-12);
  CameraCalibration odd = calib;
  odd.distortion_model = "fov";
  odd.distortion = {0.9};
  EXPECT_THROW(MakeCameraModel(odd), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
