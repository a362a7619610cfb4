// Per-segment evaluation (issue 17): a trajectory made of segments with different scales
// and frames (monocular VO re-initialized after a loss) is scored per segment.
#include <gtest/gtest.h>

#include <cmath>

#include "dvio/benchmarks/harness/evaluation.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

// Ground truth: a 3-D curve at 20 Hz for 10 s.
Trajectory GroundTruth() {
  Trajectory gt;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    TrajectoryState s;
    s.t_ns = 1'000'000'000LL + k * 50'000'000LL;
    s.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0.1 * std::sin(t), 0.2 * t, 0.05)),
                  Eigen::Vector3d(std::sin(0.5 * t) * 2, std::cos(0.3 * t), 0.2 * t));
    gt.states.push_back(s);
  }
  return gt;
}

// The estimate: segment 0 = frames [0, 90) in frame A with scale 0.5, frames [90, 100)
// lost (no pose), segment 1 = frames [100, 198) in frame B with scale 3, segment 2 =
// frames 198, 199 (too short to align). Small noise so the ATE is not exactly 0.
Trajectory SegmentedEstimate(const Trajectory& gt) {
  const SE3 A(SO3::Exp(Eigen::Vector3d(0.3, -0.2, 1.0)), Eigen::Vector3d(1, 2, 3));
  const SE3 B(SO3::Exp(Eigen::Vector3d(-1.0, 0.4, 0.1)), Eigen::Vector3d(-4, 0, 1));
  Trajectory est;
  for (int k = 0; k < 200; ++k) {
    if (k >= 90 && k < 100) continue;
    const double s = k < 100 ? 0.5 : (k < 198 ? 3.0 : 1.0);
    const SE3& T = k < 100 ? A : B;
    const SE3 g = gt.states[k].T_w_b;
    const Eigen::Vector3d noise(1e-3 * std::sin(7.0 * k), 1e-3 * std::cos(5.0 * k), 1e-3 * std::sin(3.0 * k));
    TrajectoryState x = gt.states[k];
    // p_est = s * (T^-1 applied to p_gt): aligned back by Sim(3) (1/s, T).
    x.T_w_b = SE3(T.rotation().inverse() * g.rotation(),
                  s * (T.rotation().inverse() * (g.translation() + noise - T.translation())));
    est.states.push_back(x);
  }
  return est;
}

std::vector<SegmentStart> Starts(const Trajectory& gt) {
  return {{0, 0, gt.states[0].t_ns, "start", -1},
          {1, 100, gt.states[100].t_ns, "reinit_after_loss", gt.states[95].t_ns},
          {2, 198, gt.states[198].t_ns, "reinit_after_loss", gt.states[197].t_ns}};
}

TEST(SegmentEvaluation, EachSegmentAlignedOnItsOwn) {
  const Trajectory gt = GroundTruth();
  const Trajectory est = SegmentedEstimate(gt);
  EvaluationOptions options;
  options.align = AlignMode::kSim3;
  const EvaluationResult whole = EvaluateTrajectory(gt, est, options);
  const SegmentedEvaluation seg = EvaluatePerSegment(gt, est, Starts(gt), options);
  ASSERT_EQ(seg.segments.size(), 3u);
  EXPECT_EQ(seg.num_evaluated, 2u);
  EXPECT_EQ(seg.segments[0].num_est, 90u);
  EXPECT_EQ(seg.segments[1].num_est, 98u);
  EXPECT_EQ(seg.segments[2].num_est, 2u);
  EXPECT_FALSE(seg.segments[2].evaluated);
  EXPECT_FALSE(seg.segments[2].not_evaluated.empty());
  // The recovered per-segment scales are the inverse of the simulated ones.
  EXPECT_NEAR(seg.segments[0].result.alignment.scale, 2.0, 1e-2);
  EXPECT_NEAR(seg.segments[1].result.alignment.scale, 1.0 / 3.0, 1e-2);
  // Per segment the error is the noise (~1.7 mm rms); one alignment over both is metres off.
  EXPECT_LT(seg.segments[0].result.ate_m.rmse, 3e-3);
  EXPECT_LT(seg.segments[1].result.ate_m.rmse, 3e-3);
  EXPECT_LT(seg.combined.ate_m.rmse, 3e-3);
  EXPECT_GT(whole.ate_m.rmse, 0.3);
  EXPECT_EQ(seg.combined.num_pairs, 188u);  // the evaluated segments' poses only
  EXPECT_EQ(seg.combined.align, AlignMode::kSim3);
  // Completion: the 0.5 s loss is covered (gap < 1 s) but the unevaluated last 0.1 s is not.
  EXPECT_LT(seg.combined.completion, whole.completion);
  EXPECT_NEAR(seg.combined.completion, 197.0 / 199.0, 1e-9);
}

TEST(SegmentEvaluation, OneSegmentEqualsTheWholeEvaluation) {
  const Trajectory gt = GroundTruth();
  Trajectory est = SegmentedEstimate(gt);
  est.states.resize(90);  // segment 0 only
  EvaluationOptions options;
  options.align = AlignMode::kSim3;
  const EvaluationResult whole = EvaluateTrajectory(gt, est, options);
  const SegmentedEvaluation seg = EvaluatePerSegment(gt, est, {{0, 0, gt.states[0].t_ns, "start", -1}}, options);
  ASSERT_EQ(seg.segments.size(), 1u);
  EXPECT_NEAR(seg.combined.ate_m.rmse, whole.ate_m.rmse, 1e-12);
  EXPECT_NEAR(seg.combined.completion, whole.completion, 1e-12);
}

TEST(SegmentEvaluation, NothingEvaluableIsAnError) {
  const Trajectory gt = GroundTruth();
  Trajectory est = SegmentedEstimate(gt);
  est.states.erase(est.states.begin(), est.states.end() - 2);
  EXPECT_THROW(EvaluatePerSegment(gt, est, Starts(gt), {}), std::invalid_argument);
}

TEST(SegmentEvaluation, MalformedSegmentsFileNamesFileAndLine) {
  testing::TempDir dir;
  const std::string header = "segment,first_frame_id,first_t_ns,cause,loss_t_ns\n";
  const std::string good = dir.Write("good.csv", header + "0,0,100,start,-1\n1,7,900,reinit_after_loss,800\n");
  const std::vector<SegmentStart> s = ReadSegments(good);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].segment, 1);
  EXPECT_EQ(s[1].first_frame_id, 7u);
  EXPECT_EQ(s[1].first_t_ns, 900);
  EXPECT_EQ(s[1].cause, "reinit_after_loss");
  EXPECT_EQ(s[1].loss_t_ns, 800);
  DVIO_EXPECT_THROW_WITH(ReadSegments(dir.Write("a.csv", "t,x\n")), "a.csv:1", "header");
  DVIO_EXPECT_THROW_WITH(ReadSegments(dir.Write("b.csv", header + "0,0,1x0,start,-1\n")), "b.csv:2",
                         "first_t_ns '1x0'");
  DVIO_EXPECT_THROW_WITH(ReadSegments(dir.Write("c.csv", header + "0,0,100,start,-1\n1,3,100,reinit_after_loss,1\n")),
                         "c.csv:3", "increasing");
  DVIO_EXPECT_THROW_WITH(ReadSegments(dir.Write("d.csv", header + "0,0,100,start\n")), "d.csv:2", "5 fields");
  DVIO_EXPECT_THROW_WITH(ReadSegments(dir.Write("e.csv", "")), "e.csv", "empty");
}

}  // namespace
}  // namespace dvio
