// Backend / replay options YAML (backend/options_yaml.h): a round trip reproduces every
// field exactly; malformed files (unknown key, wrong type, bad shape, syntax error, invalid
// value, missing file) throw ParseError naming the file, the line and the key.
#include "dvio/backend/options_yaml.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dvio/io/text_parsing.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

// Each test writes its files into a directory of its own (unique per test and process).
class OptionsYamlTest : public ::testing::Test {
 protected:
  std::string WriteTemp(const std::string& name, const std::string& text) const {
    return dir_.Write(name, text);
  }
  // Expects ParseError whose message contains the file, "line" info and each of `parts`.
  void ExpectError(const std::string& name, const std::string& text, int line,
                   const std::vector<std::string>& parts, bool replay = false) const;

 private:
  testing::TempDir dir_;
};

BackendOptions NonDefaultOptions() {
  BackendOptions o;
  o.num_recent_frames = 4;
  o.use_imu = false;
  o.batch = true;
  o.first_estimate_jacobians = false;
  o.front_translation_scale_m = 0.123456789012345;
  o.front_rotation_scale_rad = 0.07;
  o.max_frames_per_keyframe = 9;
  o.max_iterations = 3;
  o.step_tolerance = 1.5e-7;
  o.relative_cost_tolerance = 2e-5;
  o.relative_pose_huber = 2.5;
  o.imu_huber = 4.0;
  o.relative_pose.information_scale = 0.3;
  o.relative_pose.min_eigenvalue = 1e-7;
  o.prior_rotation_sigma_rad = 0.01;
  o.prior_position_sigma_m = 0.02;
  o.prior_velocity_sigma_m_s = 0.3;
  o.prior_gyro_bias_sigma = 0.004;
  o.prior_accel_bias_sigma = 0.05;
  o.fallback_rotation_sigma_rad = 0.6;
  o.fallback_position_sigma_m = 0.7;
  o.fallback_velocity_sigma_m_s = 0.8;
  o.T_b_c = SE3(SO3::Exp(Eigen::Vector3d(0.1, -1.2, 0.3)), Eigen::Vector3d(-0.02, 0.07, 0.001));
  o.imu.gyro_noise_density = 1.7e-4;
  o.imu.accel_noise_density = 2.1e-3;
  o.imu.gyro_random_walk = 1.9e-5;
  o.imu.accel_random_walk = 3.1e-3;
  o.imu.gyro_noise_inflation = 10.0;
  o.imu.accel_noise_inflation = 7.0;
  o.imu.random_walk_inflation = 2.0;
  o.imu.gravity_w = Eigen::Vector3d(0.01, -0.02, -9.80665);
  o.imu.scheme = ImuIntegrationScheme::kEuler;
  o.imu.max_sample_gap_ns = 40'000'000;
  return o;
}

TEST_F(OptionsYamlTest, BackendRoundTripIsExact) {
  const BackendOptions o = NonDefaultOptions();
  const std::string text = BackendOptionsToYaml(o);
  const BackendOptions back = LoadBackendOptions(WriteTemp("roundtrip.yaml", text));
  EXPECT_EQ(BackendOptionsToYaml(back), text);
  EXPECT_EQ(back.num_recent_frames, 4);
  EXPECT_FALSE(back.use_imu);
  EXPECT_FALSE(back.first_estimate_jacobians);
  EXPECT_EQ(back.front_translation_scale_m, o.front_translation_scale_m);
  EXPECT_EQ(back.relative_pose.information_scale, 0.3);
  EXPECT_EQ(back.imu.scheme, ImuIntegrationScheme::kEuler);
  EXPECT_EQ(back.imu.gravity_w, o.imu.gravity_w);
  EXPECT_EQ(back.imu.max_sample_gap_ns, 40'000'000);
  EXPECT_LT((back.T_b_c.matrix() - o.T_b_c.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  // Defaults round-trip too, and an empty map gives the defaults.
  const BackendOptions d;
  EXPECT_EQ(
      BackendOptionsToYaml(LoadBackendOptions(WriteTemp("defaults.yaml", BackendOptionsToYaml(d)))),
      BackendOptionsToYaml(d));
  EXPECT_EQ(
      BackendOptionsToYaml(LoadBackendOptions(WriteTemp("partial.yaml", "num_recent_frames: 2\n"))),
      BackendOptionsToYaml(d));
}

TEST_F(OptionsYamlTest, ReplayRoundTripAndBackendSection) {
  ReplayOptions r;
  r.sigma_t_m = 0.02;
  r.sigma_r_rad = 0.0123;
  r.seed = 42;
  r.camera_rate_hz = 10.0;
  r.init_bias_from_gt = true;
  r.backend = NonDefaultOptions();
  // What backend-replay writes: recorded inputs, then the options.
  const std::string text =
      "imu: /x/imu.csv\ngt: /x/gt.csv\ncam_yaml: none\nimu_yaml: none\n" + ReplayOptionsToYaml(r);
  const std::string path = WriteTemp("replay.yaml", text);
  const ReplayOptions back = LoadReplayOptions(path);
  EXPECT_EQ(ReplayOptionsToYaml(back), ReplayOptionsToYaml(r));
  EXPECT_EQ(back.seed, 42u);
  EXPECT_EQ(back.sigma_r_rad, 0.0123);
  // The backend section alone, from the same file.
  EXPECT_EQ(BackendOptionsToYaml(LoadBackendOptions(path)), BackendOptionsToYaml(r.backend));
  // sigma_r_deg is accepted (the flag's unit).
  const ReplayOptions deg =
      LoadReplayOptions(WriteTemp("deg.yaml", "sigma_r_deg: 0.5\nbackend: {}\n"));
  EXPECT_NEAR(deg.sigma_r_rad, 0.5 * M_PI / 180.0, 1e-15);
}

void OptionsYamlTest::ExpectError(const std::string& name, const std::string& text, int line,
                                  const std::vector<std::string>& parts, bool replay) const {
  const std::string path = WriteTemp(name, text);
  try {
    if (replay) {
      LoadReplayOptions(path);
    } else {
      LoadBackendOptions(path);
    }
    ADD_FAILURE() << name << ": no error";
  } catch (const ParseError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.file(), path) << what;
    EXPECT_EQ(e.line(), line) << what;
    for (const std::string& p : parts)
      EXPECT_NE(what.find(p), std::string::npos) << what << " / " << p;
  }
}

TEST_F(OptionsYamlTest, MalformedFilesNameFileLineAndKey) {
  ExpectError("unknown.yaml", "num_recent_frames: 2\nwindow_size: 3\n", 2,
              {"key 'window_size': unknown key"});
  ExpectError("type.yaml", "use_imu: true\nmax_iterations: many\n", 2,
              {"key 'max_iterations'", "expected an integer"});
  ExpectError("int.yaml", "num_recent_frames: 2.5\n", 1, {"num_recent_frames"});
  ExpectError("shape.yaml", "T_b_c: [1, 2]\n", 1, {"key 'T_b_c'", "list of 7 numbers"});
  ExpectError("quat.yaml", "T_b_c: [0, 0, 0, 0, 0, 0, 3]\n", 1, {"key 'T_b_c'", "unit quaternion"});
  ExpectError("imu.yaml", "imu:\n  gyro_noise_density: 1e-4\n  gyro_noize: 2\n", 3,
              {"key 'imu.gyro_noize': unknown key"});
  ExpectError("scheme.yaml", "imu:\n  scheme: rk4\n", 2, {"key 'imu.scheme'", "one of euler, midpoint"});
  ExpectError("map.yaml", "imu: 3\n", 1, {"'imu'", "map"});
  ExpectError("syntax.yaml", "num_recent_frames: 2\nuse_imu: [true\n", 3, {"YAML syntax error"});
  ExpectError("invalid.yaml", "num_recent_frames: 0\n", 1, {"key 'num_recent_frames'", "must be >= 1"});
  ExpectError("nan.yaml", "step_tolerance: .nan\n", 1, {"key 'step_tolerance'", "finite"});
  ExpectError("replay.yaml", "sigma_t_m: 0.01\nsigmat: 1\nbackend: {}\n", 2,
              {"key 'sigmat': unknown key"}, true);
  ExpectError("replay_backend.yaml", "seed: 3\nbackend:\n  batchh: true\n", 3,
              {"key 'backend.batchh': unknown key"}, true);
  EXPECT_THROW(LoadBackendOptions("/nonexistent/dvio/backend.yaml"), ParseError);
}

}  // namespace
}  // namespace dvio
