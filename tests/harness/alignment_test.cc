// Alignment with known transforms (SE3, Sim3, 4-DoF recovered to 1e-9) and the
// evaluation statistics on constructed cases.
#include "dvio/benchmarks/harness/alignment.h"

#include <gtest/gtest.h>

#include <random>

#include "dvio/benchmarks/harness/evaluation.h"

namespace dvio {
namespace {

std::vector<Eigen::Vector3d> RandomPoints(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 3.0);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(g(rng), g(rng), g(rng));
  return p;
}

std::vector<Eigen::Vector3d> Transform(const std::vector<Eigen::Vector3d>& p, const Alignment& a) {
  std::vector<Eigen::Vector3d> q;
  for (const auto& x : p) q.push_back(a.Apply(x));
  return q;
}

class AlignmentRecovery : public ::testing::TestWithParam<uint32_t> {};

TEST_P(AlignmentRecovery, Se3Sim3PosYawRecoverKnownTransformsTo1e9) {
  const uint32_t seed = GetParam();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const auto est = RandomPoints(50, seed + 100);
  Alignment truth;
  truth.T_gt_est = SE3(SO3::Exp(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.9), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 10);

  const Alignment se3 = AlignPositions(est, Transform(est, truth), AlignMode::kSe3);
  EXPECT_LT((se3.T_gt_est.inverse() * truth.T_gt_est).Log().norm(), 1e-9);
  EXPECT_EQ(se3.scale, 1.0);

  Alignment sim = truth;
  sim.scale = 0.2 + 0.3 * std::abs(u(rng));
  const Alignment sim3 = AlignPositions(est, Transform(est, sim), AlignMode::kSim3);
  EXPECT_LT((sim3.T_gt_est.inverse() * sim.T_gt_est).Log().norm(), 1e-9);
  EXPECT_NEAR(sim3.scale, sim.scale, 1e-9);

  Alignment yaw;
  yaw.T_gt_est = SE3(SO3::Exp(Eigen::Vector3d(0, 0, u(rng))), Eigen::Vector3d(u(rng), u(rng), u(rng)));
  const Alignment posyaw = AlignPositions(est, Transform(est, yaw), AlignMode::kPosYaw);
  EXPECT_LT((posyaw.T_gt_est.inverse() * yaw.T_gt_est).Log().norm(), 1e-9);
  // SE3 alignment of a full rotation is not 4-DoF: posyaw must not fit it exactly.
  const Alignment posyaw_on_se3 = AlignPositions(est, Transform(est, truth), AlignMode::kPosYaw);
  EXPECT_GT((posyaw_on_se3.T_gt_est.inverse() * truth.T_gt_est).Log().norm(), 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Seeds, AlignmentRecovery, ::testing::Values(1u, 2u, 3u, 4u, 5u));

TEST(Alignment, FirstNPosesUsesOnlyThePrefix) {
  auto est = RandomPoints(20, 7);
  Alignment truth;
  truth.T_gt_est = SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.5, 2.0)), Eigen::Vector3d(1, 2, 3));
  auto gt = Transform(est, truth);
  for (size_t i = 10; i < gt.size(); ++i) gt[i] += Eigen::Vector3d(5, -5, 5);  // drift after 10
  const Alignment first = AlignPositions(est, gt, AlignMode::kSe3, 10);
  EXPECT_LT((first.T_gt_est.inverse() * truth.T_gt_est).Log().norm(), 1e-9);
  const Alignment all = AlignPositions(est, gt, AlignMode::kSe3);
  EXPECT_GT((all.T_gt_est.inverse() * truth.T_gt_est).Log().norm(), 1e-2);
}

TEST(Alignment, RejectsTooFewOrDegeneratePoints) {
  const std::vector<Eigen::Vector3d> two = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  EXPECT_THROW(AlignPositions(two, two, AlignMode::kSe3), std::invalid_argument);
  EXPECT_NO_THROW(AlignPositions(two, two, AlignMode::kPosYaw));
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 1, 1));
  EXPECT_THROW(AlignPositions(same, same, AlignMode::kSim3), std::invalid_argument);
  EXPECT_THROW(ParseAlignMode("affine"), std::invalid_argument);
}

TEST(ComputeStats, MatchesNumpySemantics) {
  const ErrorStats s = ComputeStats({1.0, 2.0, 4.0, 3.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(30.0 / 4.0));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 4.0);
  EXPECT_EQ(ComputeStats({}).count, 0u);
}

TEST(Associate, NearestWithinMaxDtShorterDrives) {
  const std::vector<int64_t> gt = {0, 5, 10, 15, 20, 25, 30};
  const std::vector<int64_t> est = {2, 13, 40};
  const Association a = AssociateByTime(gt, est, 3);
  ASSERT_EQ(a.est_index.size(), 2u);
  EXPECT_EQ(a.gt_index[0], 0u);  // 2 is nearer 0 than 5
  EXPECT_EQ(a.gt_index[1], 3u);  // 13 -> 15
  const std::vector<int64_t> tie = {10};
  EXPECT_EQ(AssociateByTime(gt, {12, 13}, 10).gt_index.size(), 2u);
  EXPECT_EQ(AssociateByTime({0, 10}, {5}, 10).gt_index[0], 0u);  // first of equals
  EXPECT_TRUE(AssociateByTime(gt, tie, 10).gt_index.size() == 1u);
}

Trajectory MakeTrajectory(const std::vector<int64_t>& t_ns, const std::vector<SE3>& poses) {
  Trajectory t;
  for (size_t i = 0; i < t_ns.size(); ++i) t.states.push_back({t_ns[i], poses[i], {}, {}, {}});
  return t;
}

TEST(Evaluate, PerfectEstimateInAnotherFrameHasZeroErrorAndFullCompletion) {
  std::vector<int64_t> t;
  std::vector<SE3> gt, est;
  Alignment w;
  w.T_gt_est = SE3(SO3::Exp(Eigen::Vector3d(0.2, 0.1, 1.0)), Eigen::Vector3d(3, 4, 5));
  w.scale = 2.0;
  for (int i = 0; i <= 100; ++i) {
    t.push_back(i * 50'000'000LL);
    const SE3 T_w_b(SO3::Exp(Eigen::Vector3d(0.01 * i, 0.3, -0.02 * i)),
                    Eigen::Vector3d(std::cos(0.1 * i), std::sin(0.1 * i), 0.01 * i));
    gt.push_back(T_w_b);
    // est = w^-1 applied: p_est = R^T (p_gt - t) / s
    const SO3 R_est = w.T_gt_est.rotation().inverse() * T_w_b.rotation();
    est.push_back(SE3(R_est, w.T_gt_est.rotation().inverse() * (T_w_b.translation() - w.T_gt_est.translation()) / w.scale));
  }
  EvaluationOptions options;
  options.align = AlignMode::kSim3;
  const EvaluationResult r = EvaluateTrajectory(MakeTrajectory(t, gt), MakeTrajectory(t, est), options);
  EXPECT_EQ(r.num_pairs, 101u);
  EXPECT_LT(r.ate_m.max, 1e-9);
  EXPECT_LT(r.ate_rot_deg.max, 1e-7);
  EXPECT_LT(r.rpe_frame_m.max, 1e-9);
  EXPECT_NEAR(r.sim3_scale, 2.0, 1e-9);
  EXPECT_NEAR(r.scale_error_pct, 100.0, 1e-7);
  EXPECT_NEAR(r.completion, 1.0, 1e-12);
  ASSERT_EQ(r.rpe_segments.size(), 5u);
  EXPECT_LT(r.rpe_segments[0].translation_m.max, 1e-9);
  // Half the estimates missing in a block -> completion drops accordingly.
  std::vector<int64_t> t_half;
  std::vector<SE3> est_half;
  for (int i = 0; i <= 100; ++i) {
    if (i > 30 && i < 81) continue;
    t_half.push_back(t[i]);
    est_half.push_back(est[i]);
  }
  const EvaluationResult h = EvaluateTrajectory(MakeTrajectory(t, gt), MakeTrajectory(t_half, est_half), options);
  EXPECT_NEAR(h.completion, 0.49, 1e-9);  // 2.5 s gap of a 5 s span uncovered (gap > 1 s)
}

TEST(Evaluate, ConstantOffsetGivesKnownAteAndNoAssociationIsAnError) {
  std::vector<int64_t> t;
  std::vector<SE3> gt, est;
  for (int i = 0; i < 10; ++i) {
    t.push_back(i * 100'000'000LL);
    gt.push_back(SE3(SO3(), Eigen::Vector3d(i, 0.5 * i * i, 0)));
    est.push_back(SE3(SO3(), Eigen::Vector3d(i, 0.5 * i * i, 0.3)));
  }
  EvaluationOptions none;
  none.align = AlignMode::kNone;
  const EvaluationResult r = EvaluateTrajectory(MakeTrajectory(t, gt), MakeTrajectory(t, est), none);
  EXPECT_NEAR(r.ate_m.rmse, 0.3, 1e-12);
  EXPECT_NEAR(r.ate_m.std, 0.0, 1e-12);
  std::vector<int64_t> late = t;
  for (auto& x : late) x += 1'000'000'000'000LL;
  EXPECT_THROW(EvaluateTrajectory(MakeTrajectory(t, gt), MakeTrajectory(late, est), none), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
