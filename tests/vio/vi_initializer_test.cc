// Visual-inertial initialization (vio/vi_initializer.h): the static start gives gravity
// within 1 deg and the gyro bias (synthetic and the real V1_01 IMU), the closed-form
// alignment recovers scale, gravity and biases from up-to-scale camera poses of a
// simulated flight with EuRoC IMU noise, and refuses motion without excitation.
#include "dvio/vio/vi_initializer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "dvio/backend/replay.h"
#include "dvio/io/ground_truth.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

// At rest for rest_s at orientation R_w_b, then rotating and accelerating.
std::vector<ImuSample> RestThenMotion(const SO3& R_w_b, double rest_s, double total_s, const ImuBias& bias,
                                      uint64_t seed) {
  const ImuParams p;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const double rate = 200.0;
  const double sg = p.gyro_noise_density * std::sqrt(rate), sa = p.accel_noise_density * std::sqrt(rate);
  std::vector<ImuSample> out;
  for (int k = 0; k < static_cast<int>(total_s * rate); ++k) {
    const double t = k / rate;
    ImuSample s;
    s.t_ns = 1'000'000'000LL + static_cast<int64_t>(k) * 5'000'000LL;
    Eigen::Vector3d w = Eigen::Vector3d::Zero(), a_w = Eigen::Vector3d::Zero();
    if (t > rest_s) {
      w = Eigen::Vector3d(0.3, -0.5, 0.8) * std::sin(2.0 * (t - rest_s));
      a_w = Eigen::Vector3d(1.5, -1.0, 0.7) * std::sin(3.0 * (t - rest_s));
    }
    s.gyro_rad_s = w + bias.gyro + sg * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.accel_m_s2 = R_w_b.inverse() * (a_w - p.gravity_w) + bias.accel + sa * Eigen::Vector3d(n(rng), n(rng), n(rng));
    out.push_back(s);
  }
  return out;
}

TEST(ViInitializerTest, StaticStartGravityWithinOneDegreeAndGyroBias) {
  const SO3 R_w_b = SO3::Exp(Eigen::Vector3d(0.3, -0.2, 1.1));
  const ImuBias bias(Eigen::Vector3d(0.004, -0.02, 0.015), Eigen::Vector3d(0.05, -0.08, 0.06));
  const std::vector<ImuSample> imu = RestThenMotion(R_w_b, 1.5, 3.0, bias, 3);
  const ImuParams p;
  const StaticStart s = DetectStaticStart(imu, p, ViInitOptions());
  ASSERT_TRUE(s.detected) << s.message;
  const Eigen::Vector3d g_true = R_w_b.inverse() * p.gravity_w;
  EXPECT_LT(AngleDeg(s.gravity_b, g_true), 1.0) << s.message;
  EXPECT_NEAR(s.gravity_b.norm(), 9.81, 1e-9);
  EXPECT_LT((s.gyro_bias - bias.gyro).norm(), 2e-3);
  // The static prefix ends near the start of the motion (within a window).
  EXPECT_NEAR(1e-9 * static_cast<double>(s.t_end_ns - s.t_begin_ns), 1.5, 0.25);

  // Moving from the start: no static start.
  const std::vector<ImuSample> moving = RestThenMotion(R_w_b, 0.0, 3.0, bias, 4);
  EXPECT_FALSE(DetectStaticStart(moving, p, ViInitOptions()).detected);
}

TEST(ViInitializerTest, RealV101StaticStartMatchesGroundTruthGravityAndGyroBias) {
  // The real V1_01 IMU (rotors spinning on the ground: 0.2-1.2 m/s^2 of vibration) against
  // the vicon2gt ground truth (EuRoC's original V1_01 orientation is the less accurate one,
  // data/README.md), which also has the biases.
  DVIO_REQUIRE_DATA(imu_path, "euroc/V1_01_easy_head/mav0/imu0/data.csv");
  DVIO_REQUIRE_DATA(gt_path, "euroc/groundtruth/V1_01_easy_vicon2gt.csv");
  const std::vector<ImuSample> all = ReadImuCsv(imu_path);
  const Trajectory gt = ReadTrajectory(gt_path);
  ASSERT_FALSE(gt.states.empty());
  std::vector<ImuSample> imu;
  for (const ImuSample& s : all) {
    if (s.t_ns >= gt.states.front().t_ns) imu.push_back(s);
  }
  const ImuParams p;
  const StaticStart s = DetectStaticStart(imu, p, ViInitOptions());
  ASSERT_TRUE(s.detected) << s.message;
  const TrajectoryState& g0 = gt.states.front();
  const Eigen::Vector3d g_true = g0.T_w_b.rotation().inverse() * p.gravity_w;
  const double err = AngleDeg(s.gravity_b, g_true);
  std::printf("V1_01 static start: %s; gravity error %.3f deg, gyro bias error %.5f rad/s\n", s.message.c_str(), err,
              (s.gyro_bias - *g0.gyro_bias_rad_s).norm());
  EXPECT_LT(err, 1.0) << s.message;
  ASSERT_TRUE(g0.gyro_bias_rad_s.has_value());
  EXPECT_LT((s.gyro_bias - *g0.gyro_bias_rad_s).norm(), 3e-3);
  // It ends at take-off (about 3.8 s after the first ground-truth pose), not before.
  const double duration = 1e-9 * static_cast<double>(s.t_end_ns - s.t_begin_ns);
  EXPECT_GT(duration, 2.0);
  EXPECT_LT(duration, 6.0);
}

// Camera poses of a simulated flight in a "frontend world": rotated, shifted and scaled
// by 1/scale, as the monocular initializer would have them.
struct AlignmentCase {
  std::vector<AlignmentFrame> frames;
  SyntheticScenario sc;
  SE3 T_b_c;
  SO3 R_wf_w;
};

AlignmentCase MakeCase(double duration_s, double scale, uint64_t seed) {
  AlignmentCase c;
  const ImuParams p;
  c.sc = MakeSyntheticScenario(duration_s, p, seed);
  c.T_b_c = SE3(SO3::Exp(Eigen::Vector3d(1.2, -0.3, 1.5)), Eigen::Vector3d(-0.02, 0.06, 0.01));
  c.R_wf_w = SO3::Exp(Eigen::Vector3d(0.7, 0.4, -2.0));
  const Eigen::Vector3d t_wf_w(3.0, -1.0, 0.5);
  for (size_t k = 0; k < c.sc.gt.states.size(); k += 10) {  // 20 Hz
    const TrajectoryState& s = c.sc.gt.states[k];
    const SE3 T_w_c = s.T_w_b * c.T_b_c;
    c.frames.push_back({k, s.t_ns,
                        SE3(c.R_wf_w * T_w_c.rotation(), (c.R_wf_w * T_w_c.translation() + t_wf_w) / scale)});
  }
  return c;
}

TEST(ViInitializerTest, AlignmentRecoversScaleGravityAndGyroBias) {
  const double scale = 3.7;
  const AlignmentCase c = MakeCase(3.0, scale, 5);
  const ImuParams p;
  const AlignmentResult r = AlignVisualInertial(c.frames, c.sc.imu, c.T_b_c, p, ViInitOptions());
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_NEAR(r.scale / scale, 1.0, 0.01) << r.message;
  EXPECT_LT(AngleDeg(r.gravity_wf, c.R_wf_w * p.gravity_w), 1.0) << r.message;
  EXPECT_LT(AngleDeg(r.R_w_wf * r.gravity_wf, p.gravity_w), 1e-6);
  const Eigen::Vector3d bg_true = *c.sc.gt.states.front().gyro_bias_rad_s;
  EXPECT_LT((r.bias.gyro - bg_true).norm(), 2e-3) << r.bias.gyro.transpose() << " vs " << bg_true.transpose();
  const Eigen::Vector3d ba_true = *c.sc.gt.states.front().accel_bias_m_s2;
  EXPECT_LT((r.bias.accel - ba_true).norm(), 0.03) << r.bias.accel.transpose() << " vs " << ba_true.transpose();
  // The last frame's velocity (the backend starts there), in the gravity-aligned world:
  // the same as the truth up to the yaw the alignment cannot know.
  const TrajectoryState& last = c.sc.gt.states[c.frames.back().frame_id];
  const Eigen::Vector3d v_est = r.velocities_w.back();
  const Eigen::Vector3d v_true = *last.v_w_b;
  EXPECT_NEAR(v_est.norm(), v_true.norm(), 0.03 * v_true.norm() + 0.02);
  EXPECT_NEAR(v_est.z(), v_true.z(), 0.05);
  EXPECT_GT(r.condition_number, 1.0);
  EXPECT_LT(r.scale_rel_sigma, 0.02);
}

// The normal-equation solver (the default) against the original SVD path on the same
// flights (condition numbers 41-145): the same estimates to ~1e-11, the same conditioning
// measures. The scale's sigma read from the neighbouring row fails it.
TEST(ViInitializerTest, NormalEquationSolverAgreesWithSvd) {
  for (uint64_t seed : {5u, 6u, 7u}) {
    for (double window : {3.0, 6.0}) {
      const AlignmentCase c = MakeCase(window, 2.3, seed);
      const ImuParams p;
      ViInitOptions svd_options;
      svd_options.solver = AlignmentSolver::kSvd;
      const AlignmentResult a = AlignVisualInertial(c.frames, c.sc.imu, c.T_b_c, p, svd_options);
      const AlignmentResult b = AlignVisualInertial(c.frames, c.sc.imu, c.T_b_c, p, ViInitOptions());
      ASSERT_EQ(a.success, b.success) << a.message << " | " << b.message;
      std::printf("seed %llu window %.0f: scale %.12g vs %.12g, sigma %.6g vs %.6g, condition %.6g vs %.6g\n",
                  static_cast<unsigned long long>(seed), window, a.scale, b.scale, a.scale_rel_sigma,
                  b.scale_rel_sigma, a.condition_number, b.condition_number);
      EXPECT_NEAR(b.scale / a.scale, 1.0, 1e-9);
      EXPECT_NEAR(b.scale_rel_sigma / a.scale_rel_sigma, 1.0, 1e-6);
      EXPECT_NEAR(b.condition_number / a.condition_number, 1.0, 1e-6);
      EXPECT_LT((b.gravity_wf - a.gravity_wf).norm(), 1e-9 * a.gravity_wf.norm());
      EXPECT_LT((b.bias.accel - a.bias.accel).norm(), 1e-8);
      ASSERT_EQ(a.velocities_w.size(), b.velocities_w.size());
      for (size_t k = 0; k < a.velocities_w.size(); ++k) {
        EXPECT_LT((b.velocities_w[k] - a.velocities_w[k]).norm(), 1e-8) << k;
      }
    }
  }
}

TEST(ViInitializerTest, AlignmentRefusesWithoutExcitation) {
  // A constant-velocity camera (no acceleration): scale and gravity are not separable from
  // the velocity; the alignment must not claim success.
  const ImuParams p;
  std::vector<ImuSample> imu;
  std::vector<AlignmentFrame> frames;
  const SO3 R = SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.3));
  const Eigen::Vector3d v(0.5, 0.0, 0.0);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k <= 600; ++k) {
    ImuSample s;
    s.t_ns = 1'000'000'000LL + k * 5'000'000LL;
    s.gyro_rad_s = 0.0024 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.accel_m_s2 = R.inverse() * (-p.gravity_w) + 0.028 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    imu.push_back(s);
    if (k % 10 == 0) frames.push_back({static_cast<uint64_t>(k), s.t_ns, SE3(R, v * (k / 200.0) / 2.0)});
  }
  const AlignmentResult r = AlignVisualInertial(frames, imu, SE3(), p, ViInitOptions());
  EXPECT_FALSE(r.success) << r.message;
  EXPECT_FALSE(r.message.empty());
}

}  // namespace
}  // namespace dvio
