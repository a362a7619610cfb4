// The frontend hooks the VIO system uses (frontend/visual_odometry.h): the tracked-pose
// hook sees every tracked frame once, with the keyframe it was tracked against, and the
// pose it returns is the frame's pose (and a new keyframe's starting pose).
#include <gtest/gtest.h>

#include "dvio/frontend/visual_odometry.h"
#include "tests/vio/test_sequence.h"

namespace dvio {
namespace {

VisualOdometryOptions SmallVo() {
  VisualOdometryOptions o;
  o.pyramid_levels = 4;
  o.candidates_per_keyframe = 800;
  o.tracker.num_levels = 4;
  o.initializer.num_levels = 3;
  o.initializer.num_points = 800;
  o.selector.target_points = 800;
  return o;
}

TEST(FrontendHookTest, TrackedPoseHookSeesEveryTrackedFrameAndItsPoseIsKept) {
  const PinholeCamera cam(376, 240, 229.0, 229.0, 187.5, 119.5);
  const testing::TestRoom room;
  constexpr int kFrames = 30;
  std::vector<cv::Mat> images;
  for (int k = 0; k < kFrames; ++k) images.push_back(room.Render(cam, testing::TestFlightPose(k)));
  VisualOdometry vo(cam, SmallVo());
  std::vector<size_t> hooked;
  std::vector<int> refs;
  std::vector<SE3> hook_poses;
  const Eigen::Vector3d nudge(1e-4, -2e-4, 5e-5);
  vo.SetTrackedPoseHook([&](size_t index, const FrameOutput& tracked) -> std::optional<SE3> {
    EXPECT_EQ(tracked.state, FrameState::kTracked);
    EXPECT_TRUE(tracked.has_pose);
    hooked.push_back(index);
    refs.push_back(tracked.reference_frame);
    hook_poses.push_back(SE3(tracked.T_w_c.rotation(), tracked.T_w_c.translation() + nudge));
    return hook_poses.back();
  });
  int last_keyframe = -1;
  for (int k = 0; k < kFrames; ++k) {
    const int ref_before = vo.reference_frame();
    const FrameOutput f = vo.AddFrame(testing::kTestT0 + k * 50'000'000LL, images[k]);
    if (f.state == FrameState::kTracked) {
      ASSERT_FALSE(hooked.empty());
      EXPECT_EQ(hooked.back(), static_cast<size_t>(k));
      EXPECT_EQ(f.reference_frame, ref_before);
      EXPECT_EQ(f.reference_frame, last_keyframe);
    }
    if (f.is_keyframe) last_keyframe = k;
    if (f.state == FrameState::kInitialized) last_keyframe = k;
    EXPECT_EQ(vo.reference_frame(), vo.initialized() ? last_keyframe : -1);
  }
  ASSERT_GT(hooked.size(), 10u);
  // Non-keyframes keep the hook's pose exactly (keyframes get the window BA's refinement).
  const std::vector<FrameOutput>& frames = vo.frames();
  int checked = 0;
  for (size_t j = 0; j < hooked.size(); ++j) {
    const FrameOutput& f = frames[hooked[j]];
    if (f.is_keyframe) continue;
    EXPECT_LT((f.T_w_c.translation() - hook_poses[j].translation()).norm(), 1e-12);
    EXPECT_LT((f.T_w_c.rotation().inverse() * hook_poses[j].rotation()).Log().norm(), 1e-12);
    ++checked;
  }
  EXPECT_GT(checked, 5);
  // Same run without the hook: the nudged run differs (the hook's pose was used).
  VisualOdometry plain(cam, SmallVo());
  for (int k = 0; k < kFrames; ++k) plain.AddFrame(testing::kTestT0 + k * 50'000'000LL, images[k]);
  const size_t last = hooked.back();
  ASSERT_TRUE(plain.frames()[last].has_pose);
  EXPECT_GT((plain.frames()[last].T_w_c.translation() - frames[last].T_w_c.translation()).norm(), 1e-5);
}

}  // namespace
}  // namespace dvio
