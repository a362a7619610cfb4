// The frontend/backend boundary (vio/seam.h): the tracker's up-to-scale camera motion,
// converted for the backend, is exactly the relative-pose factor's measurement at the true
// body poses, with a non-trivial camera-IMU extrinsic and a non-trivial Sim(3) between the
// worlds; swapping camera and body frames, the relative-pose direction or forgetting the
// scale each breaks it (the test would catch such a change).
#include "dvio/vio/seam.h"

#include <gtest/gtest.h>

#include "dvio/factors/relative_pose_factor.h"
#include "dvio/graph/key.h"

namespace dvio {
namespace {

struct Case {
  SE3 T_b_c = SE3(SO3::Exp(Eigen::Vector3d(1.3, -0.4, 1.6)), Eigen::Vector3d(-0.021, 0.064, 0.009));
  SE3 T_w_b_ref = SE3(SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.9)), Eigen::Vector3d(1.0, 2.0, 1.2));
  SE3 T_w_b_cur = SE3(SO3::Exp(Eigen::Vector3d(0.15, 0.1, 1.1)), Eigen::Vector3d(1.3, 1.8, 1.25));
  FrontendToWorld map{2.7, SO3::Exp(Eigen::Vector3d(0.4, -0.9, 2.2)), Eigen::Vector3d(0.5, -3.0, 1.0)};

  // What the tracker reports: T_cur_ref between the frontend's camera poses.
  TrackingResult Tracking(const SE3& T_b_c_used) const {
    const SE3 T_wf_c_ref = map.ToFrontend(T_w_b_ref * T_b_c_used);
    const SE3 T_wf_c_cur = map.ToFrontend(T_w_b_cur * T_b_c_used);
    TrackingResult t;
    t.status = TrackingStatus::kOk;
    t.T_cur_ref = T_wf_c_cur.inverse() * T_wf_c_ref;
    t.information_ref_cur = Matrix6d::Identity() * 1e4;
    return t;
  }
  double ResidualNorm(const RelativePoseMeasurement& m) const {
    const RelativePoseFactor f(X(m.ref_frame_id), X(m.ref_frame_id + 1), m.T_ref_cur, Matrix6d::Identity(), T_b_c);
    return f.Evaluate(T_w_b_ref, T_w_b_cur, nullptr, nullptr).norm();
  }
};

TEST(SeamTest, TrackerMotionIsTheBackendMeasurementAtTheTruePoses) {
  const Case c;
  const RelativePoseMeasurement m = MeasurementFromTracking(7, c.Tracking(c.T_b_c), c.map.scale);
  EXPECT_EQ(m.ref_frame_id, 7u);
  EXPECT_TRUE(m.tracking_good);
  EXPECT_LT(c.ResidualNorm(m), 1e-9);

  // Each swap breaks it.
  EXPECT_GT(c.ResidualNorm(MeasurementFromTracking(7, c.Tracking(SE3()), c.map.scale)), 1e-2)
      << "body poses used as camera poses";
  EXPECT_GT(c.ResidualNorm(MeasurementFromTracking(7, c.Tracking(c.T_b_c.inverse()), c.map.scale)), 1e-2)
      << "T_c_b used as T_b_c";
  TrackingResult reversed = c.Tracking(c.T_b_c);
  reversed.T_cur_ref = reversed.T_cur_ref.inverse();
  EXPECT_GT(c.ResidualNorm(MeasurementFromTracking(7, reversed, c.map.scale)), 1e-2) << "T_ref_cur vs T_cur_ref";
  EXPECT_GT(c.ResidualNorm(MeasurementFromTracking(7, c.Tracking(c.T_b_c), 1.0)), 1e-2) << "scale forgotten";
}

TEST(SeamTest, InformationFollowsTheScaleAndTheWorldMapRoundTrips) {
  const Case c;
  TrackingResult t = c.Tracking(c.T_b_c);
  Matrix6d H = Matrix6d::Identity();
  H.diagonal() << 4e4, 5e4, 6e4, 1e3, 2e3, 3e3;
  H(0, 4) = H(4, 0) = 50.0;
  t.information_ref_cur = H;
  const RelativePoseMeasurement m = MeasurementFromTracking(3, t, c.map.scale);
  // A perturbation of T_ref_cur in frontend units and the same one in metres have the same
  // Mahalanobis length.
  Eigen::Matrix<double, 6, 1> xi_f;
  xi_f << 1e-3, -2e-3, 5e-4, 0.01, -0.02, 0.015;
  Eigen::Matrix<double, 6, 1> xi_m = xi_f;
  xi_m.tail<3>() *= c.map.scale;
  EXPECT_NEAR(xi_f.dot(H * xi_f), xi_m.dot(m.information * xi_m), 1e-9 * xi_f.dot(H * xi_f));
  // The retracted measurements agree (right perturbation, translation scales).
  const SE3 a = t.T_cur_ref.inverse().Retract(xi_f);
  const SE3 b = m.T_ref_cur.Retract(xi_m);
  EXPECT_LT((a.translation() * c.map.scale - b.translation()).norm(), 1e-12);

  const SE3 T(SO3::Exp(Eigen::Vector3d(0.3, 0.2, -0.1)), Eigen::Vector3d(4.0, -1.0, 2.0));
  const SE3 back = c.map.ToWorld(c.map.ToFrontend(T));
  EXPECT_LT((back.translation() - T.translation()).norm(), 1e-12);
  EXPECT_LT(back.rotation().Local(T.rotation()).norm(), 1e-12);
  // Anchored maps the frontend pose onto the world pose, keeping the scale.
  const FrontendToWorld a2 = FrontendToWorld::Anchored(1.9, c.map.ToFrontend(T), T * SE3::Exp(xi_f));
  const SE3 mapped = a2.ToWorld(c.map.ToFrontend(T));
  EXPECT_LT(mapped.Local(T * SE3::Exp(xi_f)).norm(), 1e-12);
  EXPECT_EQ(a2.scale, 1.9);
}

}  // namespace
}  // namespace dvio
