// Monocular VO end to end on a rendered room sequence (half EuRoC resolution for speed):
// initializes, tracks every frame, scale-aligned trajectory error small; a black frame is
// detected as a loss and the system re-initializes, keeping the trajectory so far.
#include "frontend/visual_odometry.h"

#include <gtest/gtest.h>

#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

SE3 TruePose(int k) {
  const double t = 0.05 * k;
  return SE3(SO3::Exp(Eigen::Vector3d(0.03 * std::sin(0.7 * t), 0.15 * std::sin(0.4 * t), 0.02 * t)),
             Eigen::Vector3d(0.8 * std::sin(0.5 * t), 0.2 * std::sin(0.9 * t), 0.5 * std::sin(0.3 * t)));
}

// Positions relative to frame `first`, best scale; returns RMS error / path length.
double ScaleAlignedError(const std::vector<FrameOutput>& frames, int first, int last, double* path) {
  const SE3 T0 = TruePose(first).inverse();
  const SE3 E0 = frames[first].T_w_c.inverse();
  std::vector<Eigen::Vector3d> est, tru;
  for (int k = first; k <= last; ++k) {
    if (!frames[k].has_pose) continue;
    est.push_back((E0 * frames[k].T_w_c).translation());
    tru.push_back((T0 * TruePose(k)).translation());
  }
  double num = 0, den = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    num += est[i].dot(tru[i]);
    den += est[i].squaredNorm();
  }
  const double s = num / den;
  double err = 0;
  *path = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    err += (s * est[i] - tru[i]).squaredNorm();
    if (i > 0) *path += (tru[i] - tru[i - 1]).norm();
  }
  return std::sqrt(err / est.size()) / *path;
}

TEST(VisualOdometryTest, TracksRenderedSequenceAndRecoversFromABlackFrame) {
  const testing::TestRoom room;
  const PinholeCamera cam(376, 240, 229.0, 229.0, 187.5, 119.5);
  VisualOdometryOptions opt;
  opt.pyramid_levels = 4;
  opt.tracker.num_levels = 4;
  opt.initializer.num_levels = 3;
  opt.candidates_per_keyframe = 800;
  opt.selector.target_points = 800;
  opt.initializer.num_points = 800;
  VisualOdometry vo(cam, opt);
  constexpr int kFrames = 90, kBlack = 60;
  for (int k = 0; k < kFrames; ++k) {
    const cv::Mat img = k == kBlack ? cv::Mat(240, 376, CV_32F, cv::Scalar(0)) : room.Render(cam, TruePose(k));
    vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, img);
  }
  const std::vector<FrameOutput>& f = vo.frames();
  ASSERT_EQ(f.size(), static_cast<size_t>(kFrames));
  int first_tracked = -1, posed_before_black = 0;
  for (int k = 0; k < kBlack; ++k) {
    if (f[k].has_pose) ++posed_before_black;
    if (first_tracked < 0 && f[k].state == "tracked") first_tracked = k;
  }
  EXPECT_EQ(posed_before_black, kBlack) << "every frame before the loss has a pose";
  ASSERT_GE(first_tracked, 0);
  EXPECT_LT(first_tracked, 25) << "initialized within about a second";
  EXPECT_EQ(f[kBlack].state, "lost");
  EXPECT_FALSE(f[kBlack].has_pose);
  EXPECT_EQ(vo.num_losses(), 1);
  EXPECT_EQ(vo.num_initializations(), 2) << "re-initialized after the black frame";
  EXPECT_TRUE(f[kFrames - 1].has_pose);
  double path = 0;
  const double rel = ScaleAlignedError(f, 0, kBlack - 1, &path);
  std::printf("VO on rendered room: %d keyframes, first tracked frame %d, scale-aligned RMS %.3f%% of %.2f m path\n",
              vo.num_keyframes(), first_tracked, 100 * rel, path);
  EXPECT_LT(rel, 0.02);
  EXPECT_GT(vo.MapPoints().size(), 500u);
}

}  // namespace
}  // namespace dvio
