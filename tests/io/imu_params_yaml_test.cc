// ImuParams loaders: EuRoC imu0/sensor.yaml, Kalibr imu.yaml, dvio's options YAML (round
// trip through ToYaml), and located errors for bad files.
#include <gtest/gtest.h>

#include "dvio/factors/imu_params.h"
#include "dvio/io/text_parsing.h"
#include "dvio/io/imu_params_io.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(ImuParamsTest, EurocSensorYaml) {
  DVIO_REQUIRE_DATA(path, "euroc/calibration/imu0_sensor.yaml");
  const ImuParams p = LoadImuParamsFromEurocSensorYaml(path);
  EXPECT_DOUBLE_EQ(p.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(p.gyro_random_walk, 1.9393e-05);
  EXPECT_DOUBLE_EQ(p.accel_noise_density, 2.0e-3);
  EXPECT_DOUBLE_EQ(p.accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(p.rate_hz, 200.0);
  // Discrete sigma = density * sqrt(rate).
  EXPECT_NEAR(p.GyroSigma(1.0 / 200.0), 1.6968e-04 * std::sqrt(200.0), 1e-15);
}

TEST(ImuParamsTest, KalibrYaml) {
  testing::TempDir dir;
  const std::string path = dir.Write("imu.yaml",
                                     "imu0:\n"
                                     "  T_i_b:\n  - [1.0, 0.0, 0.0, 0.0]\n  - [0.0, 1.0, 0.0, 0.0]\n"
                                     "  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n"
                                     "  accelerometer_noise_density: 0.0028\n"
                                     "  accelerometer_random_walk: 0.00086\n"
                                     "  gyroscope_noise_density: 0.00016\n"
                                     "  gyroscope_random_walk: 2.2e-05\n"
                                     "  model: calibrated\n  rostopic: /imu0\n  time_offset: 0.0\n"
                                     "  update_rate: 200.0\n");
  const ImuParams p = LoadImuParamsFromKalibrYaml(path);
  EXPECT_DOUBLE_EQ(p.accel_noise_density, 0.0028);
  EXPECT_DOUBLE_EQ(p.accel_random_walk, 0.00086);
  EXPECT_DOUBLE_EQ(p.gyro_noise_density, 0.00016);
  EXPECT_DOUBLE_EQ(p.gyro_random_walk, 2.2e-05);
  EXPECT_DOUBLE_EQ(p.rate_hz, 200.0);
  // Missing key: located error.
  const std::string bad = dir.Write("bad.yaml", "imu0:\n  accelerometer_noise_density: 0.0028\n");
  EXPECT_THROW(LoadImuParamsFromKalibrYaml(bad), ParseError);
  // Non-positive density.
  const std::string neg = dir.Write("neg.yaml",
                                    "imu0:\n  accelerometer_noise_density: -1\n  accelerometer_random_walk: 1\n"
                                    "  gyroscope_noise_density: 1\n  gyroscope_random_walk: 1\n");
  try {
    LoadImuParamsFromKalibrYaml(neg);
    ADD_FAILURE() << "negative density accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("accel_noise_density"), std::string::npos) << e.what();
  }
}

TEST(ImuParamsTest, OptionsYamlRoundTrip) {
  testing::TempDir dir;
  ImuParams p;
  p.scheme = ImuIntegrationScheme::kEuler;
  p.gyro_noise_inflation = 3.5;
  p.accel_noise_inflation = 7.25;
  p.integration_noise_density = 1e-4;
  p.gravity_w = Eigen::Vector3d(0.01, -0.02, -9.80665);
  p.max_sample_gap_ns = 12'345'678;
  p.reintegrate_gyro_bias_threshold = 2e-3;
  const ImuParams q = LoadImuParams(dir.Write("p.yaml", ImuParamsToYaml(p)));
  EXPECT_EQ(q.scheme, p.scheme);
  EXPECT_EQ(q.gyro_noise_inflation, p.gyro_noise_inflation);
  EXPECT_EQ(q.accel_noise_inflation, p.accel_noise_inflation);
  EXPECT_EQ(q.integration_noise_density, p.integration_noise_density);
  EXPECT_EQ(q.gravity_w, p.gravity_w);
  EXPECT_EQ(q.max_sample_gap_ns, p.max_sample_gap_ns);
  EXPECT_EQ(q.reintegrate_gyro_bias_threshold, p.reintegrate_gyro_bias_threshold);
  EXPECT_EQ(ImuParamsToYaml(q), ImuParamsToYaml(p));
  // Subset: defaults elsewhere.
  const ImuParams r = LoadImuParams(dir.Write("s.yaml", "scheme: euler\n"));
  EXPECT_EQ(r.scheme, ImuIntegrationScheme::kEuler);
  EXPECT_EQ(r.gyro_noise_density, ImuParams{}.gyro_noise_density);
  // Errors name the file and line.
  try {
    LoadImuParams(dir.Write("e.yaml", "gyro_noise_density: 1e-4\nscheme: rk4\n"));
    ADD_FAILURE() << "unknown scheme accepted";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), 2) << e.what();
  }
  EXPECT_THROW(LoadImuParams(dir.Write("g.yaml", "gravity_w: [0, 0]\n")), ParseError);
  EXPECT_THROW(LoadImuParams(dir.Write("n.yaml", "gyro_noise_inflation: 0\n")), ParseError);
  EXPECT_THROW(LoadImuParams(dir.Path("missing.yaml")), std::exception);
}

}  // namespace
}  // namespace dvio
