// Evaluating in a sensor's frame (ToSensorFrame, `dvio eval --sensor-frame`): a monocular VO
// reports body poses T_w_c T_c_b with the metric lever arm under its own arbitrary scale, so a
// Sim(3) of body positions cannot fit it; moved to the camera, the same estimate fits exactly.
#include <gtest/gtest.h>

#include <cmath>

#include "dvio/benchmarks/harness/evaluation.h"

namespace dvio {
namespace {

Trajectory GroundTruth() {
  Trajectory gt;
  for (int k = 0; k < 300; ++k) {
    const double t = 0.05 * k;
    TrajectoryState s;
    s.t_ns = 1'000'000'000LL + k * 50'000'000LL;
    s.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0.3 * std::sin(t), 0.4 * std::cos(0.7 * t), 0.5 * t)),
                  Eigen::Vector3d(std::sin(0.5 * t) * 2, std::cos(0.3 * t), 0.2 * t));
    s.v_w_b = Eigen::Vector3d(1, 2, 3);
    gt.states.push_back(s);
  }
  return gt;
}

// EuRoC-like camera in body: a rotation and a 7 cm lever arm.
SE3 CameraInBody() {
  return SE3(SO3::Exp(Eigen::Vector3d(0.02, -0.01, 1.57)), Eigen::Vector3d(-0.0216, -0.0647, 0.0098));
}

// What the VO writes: its camera poses in its own world at scale `s` (a Sim(3) of the true
// camera poses), then T_w_c T_c_b with the metric T_c_b.
Trajectory MonocularEstimate(const Trajectory& gt, double s) {
  const SE3 T_b_c = CameraInBody();
  const SE3 W(SO3::Exp(Eigen::Vector3d(0.3, -0.2, 1.0)), Eigen::Vector3d(1, 2, 3));  // its world
  Trajectory est;
  for (const TrajectoryState& g : gt.states) {
    const SE3 T_w_c = g.T_w_b * T_b_c;
    const SE3 T_vo_c(W.rotation() * T_w_c.rotation(), s * (W.rotation() * T_w_c.translation()) + W.translation());
    TrajectoryState x;
    x.t_ns = g.t_ns;
    x.T_w_b = T_vo_c * T_b_c.inverse();
    est.states.push_back(x);
  }
  return est;
}

TEST(SensorFrameTest, MovesEveryPoseAndDropsTheBodyState) {
  const Trajectory gt = GroundTruth();
  const Trajectory cam = ToSensorFrame(gt, CameraInBody());
  ASSERT_EQ(cam.states.size(), gt.states.size());
  for (size_t k = 0; k < gt.states.size(); ++k) {
    EXPECT_EQ(cam.states[k].t_ns, gt.states[k].t_ns);
    const SE3 expected = gt.states[k].T_w_b * CameraInBody();
    EXPECT_LT((cam.states[k].T_w_b.translation() - expected.translation()).norm(), 1e-12);
    EXPECT_LT((cam.states[k].T_w_b.rotation().inverse() * expected.rotation()).Log().norm(), 1e-12);
    EXPECT_FALSE(cam.states[k].v_w_b.has_value());
  }
}

TEST(SensorFrameTest, MonocularBodyPosesDoNotFitASim3ButTheCameraPosesDo) {
  const Trajectory gt = GroundTruth();
  EvaluationOptions o;
  o.align = AlignMode::kSim3;
  for (const double s : {0.4, 2.5}) {
    const Trajectory est = MonocularEstimate(gt, s);
    const EvaluationResult body = EvaluateTrajectory(gt, est, o);
    const EvaluationResult cam = EvaluateTrajectory(ToSensorFrame(gt, CameraInBody()),
                                                    ToSensorFrame(est, CameraInBody()), o);
    std::printf("VO scale %.1f: Sim(3) ATE body %.5f m, camera %.2e m\n", s, body.ate_m.rmse, cam.ate_m.rmse);
    EXPECT_GT(body.ate_m.rmse, 0.01) << "the lever arm under the wrong scale";
    EXPECT_LT(cam.ate_m.rmse, 1e-9);
    EXPECT_NEAR(cam.alignment.scale, 1.0 / s, 1e-9);
  }
}

}  // namespace
}  // namespace dvio
