// The sliding-window backend (issue 6) on the synthetic scenario: accuracy, the two-way
// marginalization policy (window size bounded, both kinds happen), the no-IMU and batch
// modes, degenerate input (no motion, a missing IMU interval, non-positive-definite or
// non-finite information, bad frame order) handled without NaN, and a small NEES study.
#include "dvio/backend/sliding_window.h"

#include <gtest/gtest.h>

#include "dvio/backend/replay.h"

namespace dvio {
namespace {

bool Finite(const BackendState& s) {
  return s.T_w_b.translation().allFinite() && s.v_w.allFinite() && s.bias.vector().allFinite() &&
         s.T_w_b.rotation().quaternion().coeffs().allFinite();
}

double FinalPositionError(const ReplayResult& r) {
  return (r.frames.back().estimate.T_w_b.translation() - r.frames.back().gt.T_w_b.translation())
      .norm();
}

TEST(SlidingWindowTest, SyntheticAccuracyAndPolicy) {
  ReplayOptions o;
  const SyntheticScenario sc = MakeSyntheticScenario(12.0, o.backend.imu, 1);
  const ReplayResult r = RunReplay(sc.imu, sc.gt, o);
  ASSERT_EQ(r.frames.size(), 241u);
  for (const ReplayFrame& f : r.frames) ASSERT_TRUE(Finite(f.estimate));
  EXPECT_GT(r.front_marginalizations, 10);
  EXPECT_GT(r.back_marginalizations, 10);
  EXPECT_EQ(r.warnings, 0);
  // Relative-pose noise of 1 cm per frame, chained over keyframes: drift of a few cm.
  EXPECT_LT(FinalPositionError(r), 0.15);
  // Biases estimated from zero to within 4 sigma of the window's own covariance, and the
  // gyro bias to about a milli-radian per second.
  const ReplayFrame& last = r.frames.back();
  const Eigen::Vector3d gyro_err = last.estimate.bias.gyro - *last.gt.gyro_bias_rad_s;
  const Eigen::Vector3d accel_err = last.estimate.bias.accel - *last.gt.accel_bias_m_s2;
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(gyro_err(i)), 4 * std::sqrt(r.final_covariance(9 + i, 9 + i))) << i;
    EXPECT_LT(std::abs(accel_err(i)), 4 * std::sqrt(r.final_covariance(12 + i, 12 + i))) << i;
  }
  EXPECT_LT(gyro_err.norm(), 5e-3);
  EXPECT_LT(std::sqrt(r.final_covariance(9, 9)), 2e-3);

  ReplayOptions no_imu = o;
  no_imu.backend.use_imu = false;
  const ReplayResult r2 = RunReplay(sc.imu, sc.gt, no_imu);
  for (const ReplayFrame& f : r2.frames) ASSERT_TRUE(Finite(f.estimate));
  EXPECT_EQ(r2.final_covariance.rows(), 6);
  EXPECT_LT(FinalPositionError(r2), 0.5);
}

TEST(SlidingWindowTest, WindowIsBoundedAndKeyframeIsOldest) {
  ReplayOptions o;
  const SyntheticScenario sc = MakeSyntheticScenario(3.0, o.backend.imu, 2);
  int max_size = 0;
  BackendOptions bo;
  SlidingWindowBackend backend(bo);
  backend.Initialize(sc.gt.states[0].t_ns, sc.gt.states[0].T_w_b, *sc.gt.states[0].v_w_b,
                     ImuBias());
  for (size_t i = 10; i < sc.gt.states.size(); i += 10) {
    backend.AddFrame(sc.gt.states[i].t_ns, sc.imu, std::nullopt);
    max_size = std::max(max_size, backend.window_size());
    EXPECT_TRUE(backend.window().front().keyframe);
    EXPECT_EQ(backend.reference_keyframe_id(), backend.window().front().frame_id);
  }
  EXPECT_EQ(max_size, 3);
  EXPECT_EQ(backend.NewestCovariance().rows(), 15);
}

// External keyframes (the vio System's mode): ids follow SetNextFrameId, the reference
// keyframe changes only by MarkNewestKeyframe, the window stays bounded, and measurements
// against the reference keep the estimate on the ground truth.
TEST(SlidingWindowTest, ExternalKeyframesFollowTheCaller) {
  ReplayOptions o;
  const SyntheticScenario sc = MakeSyntheticScenario(3.0, o.backend.imu, 2);
  BackendOptions bo;
  bo.external_keyframes = true;
  SlidingWindowBackend backend(bo, [](const std::string&) {});
  EXPECT_THROW(SlidingWindowBackend(BackendOptions()).MarkNewestKeyframe(), std::logic_error);
  backend.SetNextFrameId(100);
  backend.Initialize(sc.gt.states[0].t_ns, sc.gt.states[0].T_w_b, *sc.gt.states[0].v_w_b, ImuBias());
  EXPECT_EQ(backend.reference_keyframe_id(), 100u);
  uint64_t ref = 100, id = 100;
  size_t ref_index = 0;
  int max_size = 0;
  for (size_t i = 10; i < sc.gt.states.size(); i += 10) {
    id += 2;  // frame ids need not be consecutive
    backend.SetNextFrameId(id);
    RelativePoseMeasurement m;
    m.ref_frame_id = ref;
    m.T_ref_cur = (sc.gt.states[ref_index].T_w_b * bo.T_b_c).inverse() * (sc.gt.states[i].T_w_b * bo.T_b_c);
    m.information = Matrix6d::Identity() * 1e4;
    EXPECT_EQ(backend.AddFrame(sc.gt.states[i].t_ns, sc.imu, m), id);
    EXPECT_EQ(backend.reference_keyframe_id(), ref);  // never moves by itself
    max_size = std::max(max_size, backend.window_size());
    if ((i / 10) % 7 == 0) {
      backend.MarkNewestKeyframe();
      ref = id;
      ref_index = i;
      EXPECT_EQ(backend.window_size(), 1);
      EXPECT_EQ(backend.reference_keyframe_id(), id);
      EXPECT_TRUE(backend.window().front().keyframe);
    }
    EXPECT_LT((backend.Newest().T_w_b.translation() - sc.gt.states[i].T_w_b.translation()).norm(), 0.02);
  }
  EXPECT_EQ(max_size, 1 + bo.num_recent_frames);
  EXPECT_THROW(backend.SetNextFrameId(5), std::invalid_argument);
}

// Standard deviations of the newest state along the unobservable directions: world
// position (3) and yaw (the body-frame image of world z in the rotation tangent).
struct GaugeSigmas {
  Eigen::Vector3d position;
  double yaw = 0.0;
};
GaugeSigmas UnobservableSigmas(const ReplayResult& r) {
  const Eigen::MatrixXd& C = r.final_covariance;
  const SO3& R = r.frames.back().estimate.T_w_b.rotation();
  // Position tangent is body-frame: world covariance R C_pp R^T.
  const Eigen::Matrix3d C_world = R.matrix() * C.block<3, 3>(3, 3) * R.matrix().transpose();
  const Eigen::Vector3d a = R.inverse() * Eigen::Vector3d::UnitZ();
  GaugeSigmas g;
  g.position = C_world.diagonal().cwiseSqrt();
  g.yaw = std::sqrt(a.dot(C.block<3, 3>(0, 0) * a));
  return g;
}

TEST(SlidingWindowTest, FirstEstimateJacobiansAddNoInformationAlongTheGauge) {
  // Weak first-state prior on position (1 m) and rotation (0.3 rad): global position and
  // yaw are unobservable in VIO, so after 12 s they must be at least as uncertain as the
  // first-state prior made them, never more certain. The prior's information along the
  // yaw gauge (a yaw about the first position, which also rotates the velocity) is
  // 1/sigma_r^2 + |v0_xy|^2 / sigma_v^2 (the world-frame velocity prior sees yaw).
  // Without first-estimate Jacobians the relinearized factors inject information along
  // both (the ablation, checked too so that this test can fail).
  ReplayOptions o;
  o.backend.prior_position_sigma_m = 1.0;
  o.backend.prior_rotation_sigma_rad = 0.3;
  const SyntheticScenario sc = MakeSyntheticScenario(12.0, o.backend.imu, 4);
  const Eigen::Vector3d v0 = *sc.gt.states[0].v_w_b;
  const double yaw_prior_sigma =
      1.0 / std::sqrt(1.0 / std::pow(o.backend.prior_rotation_sigma_rad, 2) +
                      v0.head<2>().squaredNorm() / std::pow(o.backend.prior_velocity_sigma_m_s, 2));
  const ReplayResult fej = RunReplay(sc.imu, sc.gt, o);
  const GaugeSigmas g = UnobservableSigmas(fej);
  for (int i = 0; i < 3; ++i)
    EXPECT_GT(g.position(i), 0.98 * o.backend.prior_position_sigma_m) << i;
  EXPECT_GT(g.yaw, 0.98 * yaw_prior_sigma);

  o.backend.first_estimate_jacobians = false;
  const ReplayResult plain = RunReplay(sc.imu, sc.gt, o);
  const GaugeSigmas p = UnobservableSigmas(plain);
  EXPECT_LT(p.position.maxCoeff(), 0.95 * o.backend.prior_position_sigma_m);
  EXPECT_LT(p.yaw, 0.8 * yaw_prior_sigma);
}

TEST(SlidingWindowTest, BatchStaysCloseToWindow) {
  ReplayOptions o;
  const SyntheticScenario sc = MakeSyntheticScenario(6.0, o.backend.imu, 3);
  const ReplayResult window = RunReplay(sc.imu, sc.gt, o);
  o.backend.batch = true;
  const ReplayResult batch = RunReplay(sc.imu, sc.gt, o);
  ASSERT_EQ(batch.batch.size(), window.frames.size());
  double max_diff = 0.0;
  for (size_t i = 0; i < batch.batch.size(); ++i) {
    ASSERT_TRUE(Finite(batch.batch[i]));
    max_diff = std::max(max_diff, (batch.batch[i].T_w_b.translation() -
                                   window.frames[i].estimate.T_w_b.translation())
                                      .norm());
  }
  EXPECT_LT(max_diff, 0.1);
  const double batch_err =
      (batch.batch.back().T_w_b.translation() - batch.frames.back().gt.T_w_b.translation()).norm();
  EXPECT_LT(batch_err, 0.15);
}

TEST(SlidingWindowTest, DegenerateInputNeverGivesNaN) {
  BackendOptions bo;
  std::vector<std::string> log;
  SlidingWindowBackend backend(bo, [&](const std::string& m) { log.push_back(m); });
  // No motion: the IMU measures gravity only.
  std::vector<ImuSample> imu;
  for (int k = 0; k <= 400; ++k) {
    ImuSample s;
    s.t_ns = int64_t{5'000'000} * k;
    s.accel_m_s2 = -bo.imu.gravity_w;
    if (k < 150 || k > 200) imu.push_back(s);  // 0.25 s gap: a missing IMU interval
  }
  backend.Initialize(0, SE3(), Eigen::Vector3d::Zero(), ImuBias());
  RelativePoseMeasurement m;
  m.information = Matrix6d::Identity() * 1e4;
  for (int f = 1; f <= 40; ++f) {
    const int64_t t = int64_t{50'000'000} * f;
    m.ref_frame_id = backend.reference_keyframe_id();
    m.T_ref_cur = SE3();
    m.information = Matrix6d::Identity() * 1e4;
    if (f == 5) m.information(4, 4) = -3.0;  // not positive definite
    if (f == 6) m.information(0, 0) = std::numeric_limits<double>::quiet_NaN();
    std::optional<RelativePoseMeasurement> meas = m;
    if (f == 7) meas.reset();  // tracking lost
    backend.AddFrame(t, imu, meas);
    ASSERT_TRUE(Finite(backend.Newest())) << "frame " << f;
    EXPECT_TRUE(backend.NewestCovariance().allFinite());
  }
  EXPECT_LT(backend.Newest().T_w_b.translation().norm(), 1e-2);
  EXPECT_LT(backend.Newest().v_w.norm(), 1e-2);
  auto contains = [&](const std::string& what) {
    return std::any_of(log.begin(), log.end(),
                       [&](const std::string& l) { return l.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(contains("no IMU factor"));
  EXPECT_TRUE(contains("not positive definite"));
  EXPECT_TRUE(contains("not finite; measurement dropped"));
  // Bad frame order and a measurement against a frame that is not the keyframe: errors.
  EXPECT_THROW(backend.AddFrame(int64_t{50'000'000} * 40, imu, std::nullopt),
               std::invalid_argument);
  m.ref_frame_id = backend.reference_keyframe_id() + 100;
  EXPECT_THROW(backend.AddFrame(int64_t{50'000'000} * 41, imu, m), std::invalid_argument);
}

TEST(SlidingWindowTest, SmallNeesStudyIsPlausible) {
  // The full >= 50-run study is `dvio backend-replay --monte-carlo 50`; here 6 short runs,
  // with bounds loose enough for 6 samples but tight enough to catch a covariance that is
  // off by an order of magnitude.
  ReplayOptions o;
  const NeesStudy s = RunNeesStudy(6, 4.0, o, 100);
  EXPECT_EQ(s.dim, 15);
  EXPECT_GT(s.mean_nees, 15.0 / 4);
  EXPECT_LT(s.mean_nees, 15.0 * 4);
  EXPECT_NEAR(ChiSquareQuantile(0.975, 15), 27.488, 0.05);
  EXPECT_NEAR(ChiSquareQuantile(0.025, 15), 6.262, 0.05);
}

}  // namespace
}  // namespace dvio
