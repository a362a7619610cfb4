// Coarse tracker on noise-free rendered frames (tests/frontend/test_scene.h): recovers a
// known motion to < 1 mm and < 0.05 deg, converges from 5 cm / 3 deg away, estimates the
// brightness change, and reports failure on a black frame.
#include "dvio/frontend/coarse_tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstring>
#include <iostream>
#include <random>

#include "dvio/frontend/pixel_selector.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

struct Errors {
  double trans_m, rot_deg;
};
Errors PoseError(const SE3& estimate, const SE3& truth) {
  const SE3 d = estimate.inverse() * truth;
  return {d.translation().norm(), d.rotation().Log().norm() * 180.0 / M_PI};
}

class CoarseTrackerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cv::Mat depth;
    ref_img_ = room_.Render(cam_, T_w_ref_, &depth);
    ref_ = ImagePyramid(ref_img_, 5);
    for (const SelectedPixel& p : PixelSelector().Select(ref_, 2000)) {
      points_.push_back({Eigen::Vector2d(p.x, p.y), 1.0 / depth.at<float>(p.y, p.x), 1.0});
    }
  }
  TrackingResult TrackTo(const SE3& T_w_cur, const SE3& T_cur_ref_init, double gain = 1.0,
                         double offset = 0.0, CoarseTrackerOptions opt = {}, int coarsest_level = -1) {
    cv::Mat cur = room_.Render(cam_, T_w_cur) * gain + offset;
    CoarseTracker tracker(opt);
    tracker.SetReference(ref_, cam_, points_);
    return tracker.Track(ImagePyramid(cur, 5), T_cur_ref_init, {}, coarsest_level);
  }

  testing::TestRoom room_;
  PinholeCamera cam_ = testing::TestPinhole();
  SE3 T_w_ref_{SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3)};
  cv::Mat ref_img_;
  ImagePyramid ref_;
  std::vector<ReferencePoint> points_;
};

TEST_F(CoarseTrackerTest, RecoversKnownMotionFromIdentity) {
  ASSERT_GT(points_.size(), 1500u);
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const TrackingResult res = TrackTo(T_w_cur, SE3());
  const Errors e = PoseError(res.T_cur_ref, truth);
  EXPECT_EQ(res.status, TrackingStatus::kOk);
  EXPECT_LT(e.trans_m, 1e-3) << "rmse " << res.rmse;
  EXPECT_LT(e.rot_deg, 0.05);
  // a and b are correlated; compare the predicted intensity over the image's range.
  for (double I : {60.0, 128.0, 200.0}) EXPECT_NEAR(std::exp(res.brightness.a) * I + res.brightness.b, I, 1.5);
  EXPECT_LT(res.rmse, 3.0);
  EXPECT_GT(res.inlier_fraction, 0.95);
  // Information is symmetric positive definite.
  EXPECT_LT((res.information_right - res.information_right.transpose()).norm(), 1e-6 * res.information_right.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(res.information_right).eigenvalues().minCoeff(), 0.0);
  EXPECT_GT(res.flow_full, 5.0);
  std::printf("known motion: err %.3g mm %.3g deg, rmse %.3f, iterations %d\n", e.trans_m * 1e3,
              e.rot_deg, res.rmse, res.iterations);
}

TEST_F(CoarseTrackerTest, ConvergesFromFiveCentimetresThreeDegrees) {
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.01, 0.0)), Eigen::Vector3d(0.05, 0.0, 0.05));
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const double deg3 = 3.0 * M_PI / 180.0;
  int n = 0;
  for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0),
                                      Eigen::Vector3d(1, -1, 1).normalized()}) {
    for (const Eigen::Vector3d& dir : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0.6, -0.8)}) {
      const SE3 init = SE3(SO3::Exp(deg3 * axis), 0.05 * dir) * truth;
      ASSERT_NEAR(PoseError(init, truth).rot_deg, 3.0, 0.3);
      const TrackingResult res = TrackTo(T_w_cur, init);
      const Errors e = PoseError(res.T_cur_ref, truth);
      EXPECT_EQ(res.status, TrackingStatus::kOk);
      EXPECT_LT(e.trans_m, 1e-3) << "axis " << axis.transpose() << " dir " << dir.transpose();
      EXPECT_LT(e.rot_deg, 0.05) << "axis " << axis.transpose() << " dir " << dir.transpose();
      ++n;
    }
  }
  EXPECT_EQ(n, 6);
}

TEST_F(CoarseTrackerTest, EstimatesBrightnessChange) {
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.01, 0.0)), Eigen::Vector3d(0.02, 0.0, 0.0));
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const TrackingResult res = TrackTo(T_w_cur, SE3(), std::exp(0.2), -10.0);
  EXPECT_EQ(res.status, TrackingStatus::kOk);
  for (double I : {60.0, 128.0, 200.0}) {
    EXPECT_NEAR(std::exp(res.brightness.a) * I + res.brightness.b, std::exp(0.2) * I - 10.0, 1.5);
  }
  EXPECT_LT(PoseError(res.T_cur_ref, truth).trans_m, 1e-3);
  // With brightness estimation off the same frame tracks worse.
  CoarseTrackerOptions fixed;
  fixed.estimate_a = fixed.estimate_b = false;
  const TrackingResult bad = TrackTo(T_w_cur, SE3(), std::exp(0.2), -10.0, fixed);
  EXPECT_GT(bad.rmse, 3.0 * res.rmse);
}

TEST_F(CoarseTrackerTest, BlackFrameIsReportedAndNoReferenceToo) {
  CoarseTracker tracker;
  EXPECT_EQ(tracker.Track(ref_, SE3()).status, TrackingStatus::kNoReference);
  tracker.SetReference(ref_, cam_, points_);
  const TrackingResult res = tracker.Track(ImagePyramid(cv::Mat(480, 752, CV_32F, cv::Scalar(0)), 5), SE3());
  EXPECT_NE(res.status, TrackingStatus::kOk) << "rmse " << res.rmse << " inliers " << res.inlier_fraction;
}

// tracker.simd = auto (the batched lanes) against off (the original per-point loop): the
// normal equations, energy and counts on rendered frames, every level, off-truth poses, a
// brightness change, a cutoff that makes outliers, and without brightness estimation.
TEST_F(CoarseTrackerTest, BatchedKernelEqualsTheOriginalLoop) {
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const cv::Mat cur_img = room_.Render(cam_, T_w_cur) * 1.1 - 4.0;
  const ImagePyramid cur(cur_img, 5);
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const SE3 off = SE3(SO3::Exp(Eigen::Vector3d(0.004, 0.002, -0.003)), Eigen::Vector3d(0.01, 0.0, -0.02)) * truth;
  int cases = 0, with_outliers = 0;
  double max_rel_h = 0.0;
  for (const bool estimate_ab : {true, false}) {
    CoarseTrackerOptions o_old, o_new;
    o_old.simd = SimdMode::kOff;
    o_old.estimate_a = o_old.estimate_b = o_new.estimate_a = o_new.estimate_b = estimate_ab;
    CoarseTracker t_old(o_old), t_new(o_new);
    t_old.SetReference(ref_, cam_, points_);
    t_new.SetReference(ref_, cam_, points_);
    for (int level = 0; level < 5; ++level) {
      for (const SE3& T : {truth, off, SE3()}) {
        for (const double cutoff : {20.0, 4.0}) {
          const AffineBrightness ab{0.09, -3.5};
          Eigen::Matrix<double, 8, 8> H0, H1;
          Eigen::Matrix<double, 8, 1> g0, g1;
          int n0 = 0, n1 = 0, o0 = 0, o1 = 0;
          const double E0 = t_old.Linearize(cur, level, T, ab, cutoff, &H0, &g0, &n0, &o0);
          const double E1 = t_new.Linearize(cur, level, T, ab, cutoff, &H1, &g1, &n1, &o1);
          ASSERT_GT(n0, 0);
          EXPECT_EQ(n1, n0) << "level " << level;
          EXPECT_EQ(o1, o0) << "level " << level;
          // Float Jacobians and block sums (kernel comment in coarse_tracker.cc): rounding
          // ~1e-7 relative; a wrong Jacobian entry or weight is off by O(1).
          EXPECT_NEAR(E1, E0, 1e-6 * E0) << "level " << level;
          EXPECT_LT((H1 - H0).cwiseAbs().maxCoeff(), 1e-5 * H0.cwiseAbs().maxCoeff()) << "level " << level;
          EXPECT_LT((g1 - g0).cwiseAbs().maxCoeff(), 1e-5 * g0.cwiseAbs().maxCoeff()) << "level " << level;
          max_rel_h = std::max(max_rel_h, (H1 - H0).cwiseAbs().maxCoeff() / H0.cwiseAbs().maxCoeff());
          ++cases;
          with_outliers += o0 > 0;
        }
      }
    }
  }
  EXPECT_EQ(cases, 60);
  EXPECT_GT(with_outliers, 20);  // the outlier branch is exercised
  std::cout << "batched vs original: max |dH| / max |H| = " << max_rel_h << "\n";
  // Whole tracks: the same pose to rounding.
  CoarseTrackerOptions o_old;
  o_old.simd = SimdMode::kOff;
  const TrackingResult a = TrackTo(T_w_cur, SE3(), 1.0, 0.0, o_old), b = TrackTo(T_w_cur, SE3());
  EXPECT_EQ(a.status, TrackingStatus::kOk);
  EXPECT_LT(PoseError(b.T_cur_ref, a.T_cur_ref).trans_m, 1e-6);
  EXPECT_LT(PoseError(b.T_cur_ref, a.T_cur_ref).rot_deg, 1e-4);
}

// tracker.avx2_kernel (the intrinsics kernel) against the lane loop it rewrites: the same
// bits in H, g, the energy and the counts on rendered frames, every level, off-truth poses,
// outliers, a brightness change and without brightness estimation; and whole tracks equal.
TEST_F(CoarseTrackerTest, Avx2KernelGivesTheLaneLoopsBits) {
  if (!CoarseTrackerAvx2KernelAvailable()) GTEST_SKIP() << "no AVX2 on this CPU / build";
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const cv::Mat cur_img = room_.Render(cam_, T_w_cur) * 1.1 - 4.0;
  const ImagePyramid cur(cur_img, 5);
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const SE3 off = SE3(SO3::Exp(Eigen::Vector3d(0.004, 0.002, -0.003)), Eigen::Vector3d(0.01, 0.0, -0.02)) * truth;
  const SE3 far = SE3(SO3::Exp(Eigen::Vector3d(0.05, -0.04, 0.03)), Eigen::Vector3d(0.2, 0.1, -0.1)) * truth;
  int cases = 0, with_outliers = 0;
  for (const bool estimate_ab : {true, false}) {
    CoarseTrackerOptions o_lane, o_avx;
    o_lane.avx2_kernel = false;
    o_lane.estimate_a = o_lane.estimate_b = o_avx.estimate_a = o_avx.estimate_b = estimate_ab;
    CoarseTracker t_lane(o_lane), t_avx(o_avx);
    t_lane.SetReference(ref_, cam_, points_);
    t_avx.SetReference(ref_, cam_, points_);
    for (int level = 0; level < 5; ++level) {
      for (const SE3& T : {truth, off, far, SE3()}) {
        for (const double cutoff : {20.0, 4.0}) {
          for (const AffineBrightness ab : {AffineBrightness{0.09, -3.5}, AffineBrightness{-0.2, 7.25}}) {
            Eigen::Matrix<double, 8, 8> H0, H1;
            Eigen::Matrix<double, 8, 1> g0, g1;
            int n0 = 0, n1 = 0, o0 = 0, o1 = 0;
            const double E0 = t_lane.Linearize(cur, level, T, ab, cutoff, &H0, &g0, &n0, &o0);
            const double E1 = t_avx.Linearize(cur, level, T, ab, cutoff, &H1, &g1, &n1, &o1);
            ASSERT_GT(n0, 0);
            EXPECT_EQ(n1, n0) << "level " << level;
            EXPECT_EQ(o1, o0) << "level " << level;
            EXPECT_EQ(std::memcmp(&E0, &E1, sizeof(double)), 0) << "level " << level << ": " << E0 << " " << E1;
            EXPECT_EQ(std::memcmp(H0.data(), H1.data(), sizeof(double) * 64), 0) << "level " << level;
            EXPECT_EQ(std::memcmp(g0.data(), g1.data(), sizeof(double) * 8), 0) << "level " << level;
            ++cases;
            with_outliers += o0 > 0;
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 160);
  EXPECT_GT(with_outliers, 40);  // the outlier branch is exercised
  CoarseTrackerOptions o_lane;
  o_lane.avx2_kernel = false;
  const TrackingResult a = TrackTo(T_w_cur, SE3(), 1.1, -4.0, o_lane), b = TrackTo(T_w_cur, SE3(), 1.1, -4.0);
  EXPECT_EQ(a.status, TrackingStatus::kOk);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(std::memcmp(a.T_cur_ref.matrix().data(), b.T_cur_ref.matrix().data(), sizeof(double) * 16), 0);
}

// min_relative_decrease ends each level after its last useful step: far fewer iterations,
// the same pose to well under the tracker's precision.
TEST_F(CoarseTrackerTest, RelativeDecreaseStopCutsTheRejectedTail) {
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const SE3 start = SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.001, 0.0)), Eigen::Vector3d(0.001, 0.0, 0.0)) * truth;
  CoarseTrackerOptions full, relative;
  full.min_relative_decrease = -1;
  full.max_consecutive_rejections = 0;
  relative.max_consecutive_rejections = 0;
  const TrackingResult a = TrackTo(T_w_cur, start, 1.0, 0.0, full), b = TrackTo(T_w_cur, start, 1.0, 0.0, relative);
  EXPECT_EQ(b.status, TrackingStatus::kOk);
  EXPECT_LT(b.iterations, 0.7 * a.iterations) << a.iterations;
  EXPECT_LT(PoseError(b.T_cur_ref, truth).trans_m, 1e-3);
  EXPECT_LT(PoseError(b.T_cur_ref, a.T_cur_ref).trans_m, 1e-4);
  // max_consecutive_rejections (the default) also ends the chains of rejected steps at a
  // level's minimum: fewer iterations again, the same pose to well under the precision.
  const TrackingResult c = TrackTo(T_w_cur, start);
  EXPECT_EQ(c.status, TrackingStatus::kOk);
  EXPECT_LT(c.iterations, b.iterations) << b.iterations;
  EXPECT_LT(PoseError(c.T_cur_ref, truth).trans_m, 1e-3);
  EXPECT_LT(PoseError(c.T_cur_ref, b.T_cur_ref).trans_m, 1e-4);
  std::cout << "iterations: full " << a.iterations << ", relative stop " << b.iterations << ", + rejection stop "
            << c.iterations << "; |dt| vs relative " << PoseError(c.T_cur_ref, b.T_cur_ref).trans_m << " m\n";
}

// A start from a finer level (what a good IMU prediction allows): the same pose from a
// prediction 1 mm / 0.06 deg off, with fewer iterations; from a poor start it is the coarse
// levels that converge (the test can fail: from the finer level alone it does not).
TEST_F(CoarseTrackerTest, FinerCoarsestLevelFromAGoodPrediction) {
  const SE3 T_w_cur = T_w_ref_ * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const SE3 truth = T_w_cur.inverse() * T_w_ref_;
  const SE3 good = SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.001, 0.0)), Eigen::Vector3d(0.001, 0.0, 0.0)) * truth;
  const TrackingResult all = TrackTo(T_w_cur, good), fine = TrackTo(T_w_cur, good, 1.0, 0.0, {}, 1);
  EXPECT_EQ(fine.status, TrackingStatus::kOk);
  EXPECT_LT(fine.iterations, all.iterations);
  EXPECT_LT(PoseError(fine.T_cur_ref, truth).trans_m, 1e-3);
  EXPECT_LT(PoseError(fine.T_cur_ref, all.T_cur_ref).trans_m, 2e-4);
  EXPECT_DOUBLE_EQ(fine.level_rmse[4], 0.0);  // the skipped levels report nothing
  const TrackingResult poor_all = TrackTo(T_w_cur, SE3()), poor_fine = TrackTo(T_w_cur, SE3(), 1.0, 0.0, {}, 0);
  EXPECT_LT(PoseError(poor_all.T_cur_ref, truth).trans_m, 1e-3);
  EXPECT_GT(PoseError(poor_fine.T_cur_ref, truth).trans_m, PoseError(poor_all.T_cur_ref, truth).trans_m);
}

TEST(ConstantVelocityTest, ExtrapolatesUniformMotion) {
  const SE3 step(SO3::Exp(Eigen::Vector3d(0.01, 0.02, -0.01)), Eigen::Vector3d(0.1, 0, 0.02));
  const SE3 T0_ref = step, T1_ref = step * step;
  const SE3 T2 = ConstantVelocityStart(T1_ref, T0_ref);
  EXPECT_LT(PoseError(T2, step * step * step).trans_m, 1e-12);
}

}  // namespace
}  // namespace dvio

namespace dvio {
namespace {

TEST(CoarseTrackerOptionsTest, TrustRegionOptionsCarryTheTrackerConstants) {
  CoarseTrackerOptions o;
  o.lambda_initial = 0.02;
  o.lambda_min = 1e-5;
  o.lambda_max = 1e5;
  o.lambda_increase = 3;
  o.lambda_decrease = 1.5;
  o.convergence_step = 1e-4;
  o.min_relative_decrease = 3e-5;
  o.max_consecutive_rejections = 4;
  const TrustRegionOptions t = TrackerTrustRegionOptions(o, 17);
  EXPECT_EQ(t.max_consecutive_rejections, 4);
  EXPECT_EQ(t.max_iterations, 17);
  EXPECT_EQ(t.initial_lambda, 0.02);
  EXPECT_EQ(t.min_lambda, 1e-5);
  EXPECT_EQ(t.max_lambda, 1e5);
  EXPECT_EQ(t.lambda_increase, 3);
  EXPECT_EQ(t.lambda_decrease, 1.5);
  EXPECT_EQ(t.step_norm_tolerance, 1e-4);
  EXPECT_EQ(t.function_tolerance, 3e-5);
  EXPECT_EQ(t.scaling, TrustRegionOptions::Scaling::kDiagonal);
  EXPECT_EQ(t.damping_update, TrustRegionOptions::DampingUpdate::kMultiplicativeClamped);
  EXPECT_EQ(t.acceptance, TrustRegionOptions::Acceptance::kCostDecrease);
  EXPECT_NO_THROW(ValidateTrustRegionOptions(t));
  o.lambda_min = 0;  // the clamped update needs a positive floor
  EXPECT_THROW(TrustRegionMinimizer(TrackerTrustRegionOptions(o, 1)), std::invalid_argument);
}

// SetReference's cell sort: the counting passes give std::stable_sort's order (equal keys in
// input order), on dense key ranges with many duplicates, negative keys, one element, and
// ranges wide enough for the fallback.
TEST(StableSortByRowColTest, EqualsStableSort) {
  struct Cell {
    int row, col;
    int index;
  };
  std::mt19937 rng(5);
  std::vector<Cell> scratch;
  std::vector<int> counts;
  int sorted_runs = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = trial == 0 ? 0 : trial == 1 ? 1 : static_cast<int>(rng() % 3000);
    const int rows = 1 + static_cast<int>(rng() % 300), cols = 1 + static_cast<int>(rng() % 400);
    const int spread = trial % 10 == 9 ? 1000000 : 1;  // wide keys: the std::stable_sort fallback
    const int lo = trial % 3 == 0 ? -5 : 0;
    std::vector<Cell> v(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      v[i] = {lo + static_cast<int>(rng() % rows) * spread, lo + static_cast<int>(rng() % cols), i};
    }
    std::vector<Cell> expected = v;
    std::stable_sort(expected.begin(), expected.end(),
                     [](const Cell& a, const Cell& b) { return a.row != b.row ? a.row < b.row : a.col < b.col; });
    StableSortByRowCol(&v, &scratch, &counts);
    ASSERT_EQ(v.size(), expected.size());
    for (size_t i = 0; i < v.size(); ++i) {
      ASSERT_EQ(v[i].index, expected[i].index) << "trial " << trial << " position " << i;
      ASSERT_EQ(v[i].row, expected[i].row);
      ASSERT_EQ(v[i].col, expected[i].col);
    }
    sorted_runs += n > 1;
  }
  EXPECT_GT(sorted_runs, 190);
}

}  // namespace
}  // namespace dvio
