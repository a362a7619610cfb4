// The final trajectory's two steps (vio/final_trajectory.h): composing every frame from the
// final keyframe poses and the tracker's relative poses, and the Sim(3) that maps the
// frontend's world onto the backend's metric one. Each test fails if a convention is swapped
// (T_cur_ref for T_ref_cur, the online pose for the final one) or the rotation is taken from
// the positions alone (the straight-path case).
#include "dvio/vio/final_trajectory.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

namespace dvio {
namespace {

SE3 RandomPose(std::mt19937& rng, double t_scale = 2.0) {
  std::normal_distribution<double> n(0.0, 1.0);
  return SE3(SO3::Exp(Eigen::Vector3d(n(rng), n(rng), n(rng))),
             t_scale * Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

double PoseDistance(const SE3& a, const SE3& b) { return (a.inverse() * b).Log().norm(); }

TEST(FinalTrajectoryTest, FramesComposeOnTheirReferencesFinalPose) {
  std::mt19937 rng(7);
  // Frames 0..9; keyframes 0, 4 and 8; frames 1-3 and 4 tracked on 0, 5-8 on 4, 9 on 8.
  const int n = 10;
  std::vector<FinalFrameInput> in(n);
  std::vector<std::optional<SE3>> kf(n);
  for (int i = 0; i < n; ++i) {
    in[i].has_pose = true;
    in[i].T_wf_c = RandomPose(rng);  // the online pose: must not be used where a final one exists
    in[i].is_keyframe = i % 4 == 0;
    if (i > 0) {
      in[i].use_tracking = true;
      in[i].reference_frame = i <= 4 ? 0 : i <= 8 ? 4 : 8;
      in[i].T_cur_ref = RandomPose(rng, 0.3);
    }
    if (in[i].is_keyframe) kf[i] = RandomPose(rng);
  }
  // Frame 2: tracking not trusted (the IMU gate): its online pose. Frame 3: no pose at all.
  in[2].use_tracking = false;
  in[3].has_pose = false;
  const std::vector<std::optional<SE3>> out = ComposeFinalCameraPoses(in, kf);
  ASSERT_EQ(out.size(), static_cast<size_t>(n));
  for (int i : {0, 4, 8}) {
    ASSERT_TRUE(out[i]);
    EXPECT_LT(PoseDistance(*out[i], *kf[i]), 1e-12) << "keyframe " << i;
  }
  for (int i : {1, 5, 6, 7, 9}) {
    ASSERT_TRUE(out[i]);
    const SE3 expected = *kf[in[i].reference_frame] * in[i].T_cur_ref.inverse();
    EXPECT_LT(PoseDistance(*out[i], expected), 1e-12) << "frame " << i;
    // The other direction of the relative pose is a different pose.
    EXPECT_GT(PoseDistance(*out[i], *kf[in[i].reference_frame] * in[i].T_cur_ref), 1e-3);
  }
  ASSERT_TRUE(out[2]);
  EXPECT_LT(PoseDistance(*out[2], in[2].T_wf_c), 1e-12);
  EXPECT_FALSE(out[3]);
  // A keyframe without a final pose is not a reference: its frames keep the online pose (and
  // it, tracked on keyframe 0 before it became one, is composed on 0 like any frame).
  kf[4].reset();
  const std::vector<std::optional<SE3>> without = ComposeFinalCameraPoses(in, kf);
  for (int i : {5, 6, 7}) EXPECT_LT(PoseDistance(*without[i], in[i].T_wf_c), 1e-12) << "frame " << i;
  EXPECT_LT(PoseDistance(*without[4], *kf[0] * in[4].T_cur_ref.inverse()), 1e-12);
  EXPECT_THROW(ComposeFinalCameraPoses(in, std::vector<std::optional<SE3>>(n - 1)), std::invalid_argument);
}

// src = poses in an arbitrary world and unit; ref = the same poses through a known Sim(3).
struct Sim3Case {
  double scale = 2.7;
  SO3 R = SO3::Exp(Eigen::Vector3d(0.4, -0.9, 2.2));
  Eigen::Vector3d t = Eigen::Vector3d(0.5, -3.0, 1.0);
  SE3 Map(const SE3& T) const { return SE3(R * T.rotation(), scale * (R * T.translation()) + t); }
};

TEST(FinalTrajectoryTest, FitRecoversTheSimilarity) {
  std::mt19937 rng(11);
  const Sim3Case c;
  std::vector<SE3> src, ref;
  for (int i = 0; i < 40; ++i) {
    src.push_back(RandomPose(rng));
    ref.push_back(c.Map(src.back()));
  }
  const Sim3Fit fit = FitSim3ToReference(src, ref);
  EXPECT_NEAR(fit.scale, c.scale, 1e-9);
  EXPECT_LT((fit.R.inverse() * c.R).Log().norm(), 1e-9);
  EXPECT_LT((fit.t - c.t).norm(), 1e-9);
  EXPECT_EQ(fit.num_pairs, 40);
  EXPECT_LT(fit.position_rms, 1e-9);
  EXPECT_LT(fit.rotation_rms_deg, 1e-7);
  for (size_t i = 0; i < src.size(); ++i) EXPECT_LT(PoseDistance(fit.Apply(src[i]), ref[i]), 1e-9);

  // Noisy reference (1 cm, 0.1 deg): the estimate stays close, the residuals say how noisy.
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<SE3> noisy;
  for (const SE3& T : ref) {
    noisy.push_back(T * SE3(SO3::Exp(0.1 * M_PI / 180.0 * Eigen::Vector3d(n(rng), n(rng), n(rng))),
                            0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng))));
  }
  const Sim3Fit nf = FitSim3ToReference(src, noisy);
  EXPECT_NEAR(nf.scale, c.scale, 0.01 * c.scale);
  EXPECT_LT((nf.R.inverse() * c.R).Log().norm(), 0.2 * M_PI / 180.0);
  EXPECT_GT(nf.position_rms, 0.005);
  EXPECT_LT(nf.position_rms, 0.03);
  EXPECT_GT(nf.rotation_rms_deg, 0.05);
  EXPECT_LT(nf.rotation_rms_deg, 0.3);
}

TEST(FinalTrajectoryTest, StraightPathStillFixesTheRollAboutIt) {
  // All positions on one line: their cross-covariance leaves the rotation about the line
  // free (Umeyama on positions would return any roll); the orientations fix it.
  std::mt19937 rng(3);
  const Sim3Case c;
  std::vector<SE3> src, ref;
  for (int i = 0; i < 30; ++i) {
    const SE3 T(SO3::Exp(Eigen::Vector3d(0.01 * i, -0.3, 0.02 * i)), Eigen::Vector3d(0.1 * i, 0.0, 0.0));
    src.push_back(T);
    ref.push_back(c.Map(T));
  }
  const Sim3Fit fit = FitSim3ToReference(src, ref);
  EXPECT_LT((fit.R.inverse() * c.R).Log().norm(), 1e-9);
  EXPECT_NEAR(fit.scale, c.scale, 1e-9);
}

TEST(FinalTrajectoryTest, FitRefusesWhatItCannotSolve) {
  std::mt19937 rng(5);
  std::vector<SE3> two = {RandomPose(rng), RandomPose(rng)};
  EXPECT_THROW(FitSim3ToReference(two, two), std::invalid_argument);  // fewer than 3 pairs
  std::vector<SE3> three = {RandomPose(rng), RandomPose(rng), RandomPose(rng)};
  EXPECT_THROW(FitSim3ToReference(three, two), std::invalid_argument);  // sizes differ
  // The same position everywhere: no scale.
  std::vector<SE3> still;
  for (int i = 0; i < 5; ++i) still.push_back(SE3(SO3::Exp(Eigen::Vector3d(0.1 * i, 0, 0)), Eigen::Vector3d(1, 2, 3)));
  EXPECT_THROW(FitSim3ToReference(still, still), std::invalid_argument);
  // A mirrored path (ref = -src about the centroid, same orientations): no positive scale.
  std::vector<SE3> src, mirrored;
  for (int i = 0; i < 10; ++i) {
    src.push_back(SE3(SO3(), Eigen::Vector3d(0.3 * i, 0.1 * i * i, 0.0)));
    mirrored.push_back(SE3(SO3(), -src.back().translation()));
  }
  EXPECT_THROW(FitSim3ToReference(src, mirrored), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
