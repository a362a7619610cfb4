// Real EuRoC data (Forster et al. T-RO 2017 preintegration against ground truth with
// velocity and biases): generous bounds only; the numbers themselves come from
// `dvio imu --tables` (see factors/imu_consistency.h) and go in the report.
#include <gtest/gtest.h>

#include "dvio/benchmarks/harness/imu_consistency.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

void CheckSequence(const std::string& imu_path, const std::string& gt_path, double max_nees_1s) {
  const auto imu = ReadImuCsv(imu_path);
  const Trajectory gt = ReadTrajectory(gt_path);
  ASSERT_TRUE(gt.HasVelocityAndBiases());
  ImuParams params;
  ImuEvaluationOptions options;
  options.consistency_stride = 4;  // keep the test fast
  const auto rows = EvaluateImuConsistency(imu, gt, params, options);
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& r : rows) {
    EXPECT_GT(r.count, 100) << r.window_s;
    EXPECT_NEAR(r.actual_window_s, r.window_s, 0.01);
    // Datasheet noise is optimistic on real data (NEES >> 9), but a broken covariance or
    // residual (wrong frame, sign, gravity) gives NEES of 1e5 and more, and errors of metres.
    EXPECT_GT(r.mean_nees, 1.0);
    EXPECT_LT(r.mean_nees, r.window_s >= 1.0 ? max_nees_1s : 5000.0) << r.window_s;
    EXPECT_LT(r.median_rotation_error_deg, 0.5) << r.window_s;
    EXPECT_LT(r.median_velocity_error_m_s, 0.2) << r.window_s;
    EXPECT_LT(r.median_position_error_m, 0.1) << r.window_s;
  }
  // The error grows with the window.
  EXPECT_LT(rows[0].median_position_error_m, rows[3].median_position_error_m);
  const auto dr = EvaluateDeadReckoning(imu, gt, params);
  ASSERT_EQ(dr.size(), 3u);
  EXPECT_LT(dr[0].median_position_error_m, 0.1);   // 1 s
  EXPECT_LT(dr[1].median_position_error_m, 0.4);   // 2 s
  EXPECT_LT(dr[2].median_position_error_m, 2.5);   // 5 s
  EXPECT_LT(dr[0].median_position_error_m, dr[2].median_position_error_m);
}

TEST(ImuRealDataTest, V102ExcerptAgainstGroundTruth) {
  DVIO_REQUIRE_DATA(imu, "euroc/V1_02_medium_imu_excerpt/mav0/imu0/data.csv");
  DVIO_REQUIRE_DATA(gt, "euroc/V1_02_medium_imu_excerpt/mav0/gt0/data.csv");
  CheckSequence(imu, gt, 5000.0);
}

TEST(ImuRealDataTest, V101AgainstVicon2gt) {
  DVIO_REQUIRE_DATA(imu, "euroc/V1_01_easy_head/mav0/imu0/data.csv");
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V1_01_easy_vicon2gt.csv");
  CheckSequence(imu, gt, 5000.0);
}

}  // namespace
}  // namespace dvio
