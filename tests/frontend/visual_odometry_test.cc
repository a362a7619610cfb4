// Monocular VO end to end on a rendered room sequence (half EuRoC resolution for speed):
// initializes, tracks every frame, scale-aligned trajectory error small; a black frame, a
// frozen (repeated) frame and a pose jump are detected as losses and the system
// re-initializes, keeping the trajectory so far; an external (IMU) pose prediction bridges
// a jump that the constant-velocity start cannot.
#include "dvio/frontend/visual_odometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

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

VisualOdometryOptions SmallOptions() {
  VisualOdometryOptions opt;
  opt.pyramid_levels = 4;
  opt.tracker.num_levels = 4;
  opt.initializer.num_levels = 3;
  opt.candidates_per_keyframe = 800;
  opt.selector.target_points = 800;
  opt.initializer.num_points = 800;
  return opt;
}

PinholeCamera SmallCamera() { return PinholeCamera(376, 240, 229.0, 229.0, 187.5, 119.5); }

TEST(VisualOdometryTest, TracksRenderedSequenceAndRecoversFromABlackFrame) {
  const testing::TestRoom room;
  const PinholeCamera cam = SmallCamera();
  VisualOdometry vo(cam, SmallOptions());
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
    if (first_tracked < 0 && f[k].state == FrameState::kTracked) first_tracked = k;
  }
  EXPECT_EQ(posed_before_black, kBlack) << "every frame before the loss has a pose";
  ASSERT_GE(first_tracked, 0);
  EXPECT_LT(first_tracked, 25) << "initialized within about a second";
  EXPECT_EQ(f[kBlack].state, FrameState::kLost);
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
  // Final keyframe poses: every keyframe once, in id order; every map point's host is one
  // of them (marginalized points keep their host, none dangles).
  const std::vector<KeyframePose> kfs = vo.KeyframePoses();
  ASSERT_EQ(static_cast<int>(kfs.size()), vo.num_keyframes());
  for (size_t i = 0; i < kfs.size(); ++i) EXPECT_EQ(kfs[i].id, static_cast<int>(i));
  for (const MapPoint& p : vo.MapPoints()) {
    ASSERT_GE(p.host_keyframe, 0);
    ASSERT_LT(p.host_keyframe, vo.num_keyframes());
    EXPECT_NEAR((kfs[p.host_keyframe].T_w_c.inverse() * p.p_w).z(), p.depth, 1e-9 * p.depth);
  }
}

// The initializer estimates each frame it holds once, with the inverse depths of that moment;
// at its success they are tracked again against the new keyframe's reference
// (retrack_max_frames): each held frame gets that keyframe as reference, an ok tracking
// result, and a pose at least as good as the initializer's (scale-aligned over the frames up
// to the second keyframe, relative to frame 0). retrack_max_frames = 0 keeps the old poses.
TEST(VisualOdometryTest, InitializerFramesAreTrackedAgainAtSuccess) {
  const testing::TestRoom room;
  const PinholeCamera cam = SmallCamera();
  auto run = [&](int retrack, int* held, int* retracked) {
    VisualOdometryOptions o = SmallOptions();
    o.retrack_max_frames = retrack;
    VisualOdometry vo(cam, o);
    for (int k = 0; k < 40; ++k) vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, room.Render(cam, TruePose(k)));
    const std::vector<FrameOutput>& f = vo.frames();
    int second = -1;
    for (size_t k = 1; k < f.size() && second < 0; ++k) {
      if (f[k].is_keyframe) second = static_cast<int>(k);
    }
    EXPECT_GT(second, 2) << "the initializer held frames";
    *held = 0;
    *retracked = 0;
    for (int k = 1; k < second; ++k) {
      ++*held;
      EXPECT_TRUE(f[k].has_pose);
      if (f[k].reference_frame == second && f[k].tracking.status == TrackingStatus::kOk) ++*retracked;
    }
    EXPECT_EQ(vo.num_retracked_initializer_frames(), *retracked);
    double path = 0;
    return ScaleAlignedError(f, 0, second, &path);
  };
  int held_on = 0, retracked_on = 0, held_off = 0, retracked_off = 0;
  const double err_on = run(40, &held_on, &retracked_on);
  const double err_off = run(0, &held_off, &retracked_off);
  std::printf("initializer frames: %d held, %d tracked again; scale-aligned RMS up to the second keyframe "
              "%.3f%% (initializer's poses %.3f%%)\n", held_on, retracked_on, 100 * err_on, 100 * err_off);
  EXPECT_EQ(held_on, held_off);
  EXPECT_EQ(retracked_on, held_on) << "every held frame tracks on the new map";
  EXPECT_EQ(retracked_off, 0);
  EXPECT_LT(err_on, err_off);
}

// Frames 0..n-1 of TruePose, rendered once for all the loss tests.
const std::vector<cv::Mat>& RoomFrames() {
  static const std::vector<cv::Mat> frames = [] {
    const testing::TestRoom room;
    std::vector<cv::Mat> f;
    for (int k = 0; k < 66; ++k) f.push_back(room.Render(SmallCamera(), TruePose(k)));
    return f;
  }();
  return frames;
}

constexpr int kLossFrame = 40;

// Feeds RoomFrames() to `vo` (20 Hz), frame kLossFrame replaced by `replacement`.
void FeedRoomWith(VisualOdometry* vo, const cv::Mat& replacement) {
  const std::vector<cv::Mat>& frames = RoomFrames();
  for (size_t k = 0; k < frames.size(); ++k) {
    vo->AddFrame(static_cast<int64_t>(k) * 50'000'000, static_cast<int>(k) == kLossFrame ? replacement : frames[k]);
  }
}

// Runs the VO over RoomFrames() with frame kLossFrame replaced by `bad`; checks the loss is
// reported at that frame (detail containing `cause`), the poses before it are kept and the
// system re-initializes afterwards.
void ExpectLossAndRecovery(const cv::Mat& bad, const std::string& cause) {
  VisualOdometry vo(SmallCamera(), SmallOptions());
  FeedRoomWith(&vo, bad);
  const std::vector<FrameOutput>& f = vo.frames();
  for (int k = 0; k < kLossFrame; ++k) EXPECT_TRUE(f[k].has_pose) << "frame " << k << " keeps its pose";
  EXPECT_EQ(f[kLossFrame].state, FrameState::kLost);
  EXPECT_FALSE(f[kLossFrame].has_pose);
  EXPECT_NE(f[kLossFrame].detail.find(cause), std::string::npos) << f[kLossFrame].detail;
  EXPECT_EQ(vo.num_losses(), 1);
  EXPECT_EQ(vo.num_initializations(), 2) << "re-initialized after the loss";
  EXPECT_TRUE(f.back().has_pose);
  double path = 0;
  const double err = ScaleAlignedError(f, 0, kLossFrame - 1, &path);
  std::printf("pre-loss error %.4f%% of %.2f m\n", 100 * err, path);
  EXPECT_LT(err, 0.02) << "trajectory before the loss intact";
}

TEST(VisualOdometryTest, FrozenFrameIsALossAndRecovers) {
  // A stalled driver repeats the previous image: it would track "perfectly" with zero motion.
  ExpectLossAndRecovery(RoomFrames()[kLossFrame - 1].clone(), "frozen");
}

TEST(VisualOdometryTest, PoseJumpIsALossAndRecovers) {
  const testing::TestRoom room;
  const SE3 jump(SO3::Exp(Eigen::Vector3d(0.0, 0.7, 0.1)), Eigen::Vector3d(1.0, -0.3, 0.5));
  ExpectLossAndRecovery(room.Render(SmallCamera(), TruePose(kLossFrame) * jump), "tracking");
}

TEST(VisualOdometryTest, ExternalPredictionBridgesAJump) {
  // From frame kLossFrame on, the camera is displaced by `jump` (0.35 m, 8 deg): the
  // constant-velocity start cannot reach it; the exact (IMU-like) prediction can.
  const testing::TestRoom room;
  const SE3 jump(SO3::Exp(Eigen::Vector3d(0.0, 0.14, 0.0)), Eigen::Vector3d(0.35, 0.0, 0.0));
  auto truth = [&](int k) { return k < kLossFrame ? TruePose(k) : TruePose(k) * jump; };
  std::vector<cv::Mat> jumped;
  for (int k = kLossFrame; k < kLossFrame + 4; ++k) jumped.push_back(room.Render(SmallCamera(), truth(k)));
  for (const bool predict : {false, true}) {
    VisualOdometry vo(SmallCamera(), SmallOptions());
    for (int k = 0; k < kLossFrame + 4; ++k) {
      const cv::Mat& img = k < kLossFrame ? RoomFrames()[k] : jumped[k - kLossFrame];
      std::optional<SE3> prediction;
      if (predict && k == kLossFrame) {
        // Truth mapped into the VO frame: T_v_c(k) = T_v_c(k-1) T_true(k-1)^-1 T_true(k),
        // translation in the VO's scale (from the trajectory so far).
        double path = 0;
        ScaleAlignedError(vo.frames(), 0, k - 1, &path);
        double est_path = 0;
        for (int j = 1; j < k; ++j) {
          est_path += (vo.frames()[j].T_w_c.translation() - vo.frames()[j - 1].T_w_c.translation()).norm();
        }
        const SE3 d = truth(k - 1).inverse() * truth(k);
        prediction = vo.frames()[k - 1].T_w_c * SE3(d.rotation(), d.translation() * (est_path / path));
      }
      vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, img, prediction);
    }
    const FrameOutput& f = vo.frames()[kLossFrame];
    std::printf("jump of 0.35 m / 8 deg, %s prediction: %s %s\n", predict ? "with" : "without", ToString(f.state),
                f.detail.c_str());
    if (predict) {
      EXPECT_EQ(f.state, FrameState::kTracked) << f.detail;
      EXPECT_EQ(vo.num_losses(), 0);
      for (int k = kLossFrame; k < kLossFrame + 4; ++k) EXPECT_EQ(vo.frames()[k].state, FrameState::kTracked) << k;
    } else {
      EXPECT_EQ(f.state, FrameState::kLost) << "the jump is outside the constant-velocity basin";
    }
  }
}

TEST(VisualOdometryTest, ScaleCheckDeclaresALossAndReinitializes) {
  // health.loss_window_scale: a keyframe whose window_scale exceeds the bound is a loss
  // ("scale check") and the system re-initializes. A bound of 1e-9 fires at the first keyframe
  // the BA moves at all; 0 (off) never; the default-like bound 1.0 never on this clean room.
  for (const double bound : {0.0, 1e-9, 1.0}) {
    VisualOdometryOptions opt = SmallOptions();
    opt.health.loss_window_scale = bound;
    VisualOdometry vo(SmallCamera(), opt);
    const std::vector<cv::Mat>& frames = RoomFrames();
    for (size_t k = 0; k < frames.size(); ++k) vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, frames[k]);
    int first_loss = -1;
    double max_scale = 0.0;
    for (size_t k = 0; k < vo.frames().size(); ++k) {
      const FrameOutput& f = vo.frames()[k];
      if (std::isfinite(f.health.window_scale)) max_scale = std::max(max_scale, std::abs(f.health.window_scale));
      if (f.state == FrameState::kLost && first_loss < 0) first_loss = static_cast<int>(k);
    }
    std::printf("loss_window_scale %g: losses %d (scale %d), first at %d, max |window_scale| %.4f\n", bound,
                vo.num_losses(), vo.num_scale_losses(), first_loss, max_scale);
    if (bound == 1e-9) {
      ASSERT_GE(first_loss, 0);
      const FrameOutput& f = vo.frames()[first_loss];
      EXPECT_NE(f.detail.find("scale check"), std::string::npos) << f.detail;
      EXPECT_FALSE(f.has_pose);
      EXPECT_GE(vo.num_scale_losses(), 1);
      EXPECT_EQ(vo.num_scale_losses(), vo.num_losses());
      EXPECT_GE(vo.num_initializations(), 2) << "re-initialized after the scale check";
      for (int k = 0; k < first_loss; ++k) EXPECT_TRUE(vo.frames()[k].has_pose) << k;
    } else {
      EXPECT_EQ(vo.num_losses(), 0);
      EXPECT_EQ(vo.num_scale_losses(), 0);
      EXPECT_LT(max_scale, 1.0);
    }
  }
}

TEST(VisualOdometryTest, JumpFrameIsNeverAKeyframeAndTheNextFrameTracks) {
  // Frame kLossFrame is seen 3 deg rotated off the smooth path and with strong noise (RMSE
  // well above the previous frame's): with the jump rule it keeps its tracked pose but is
  // flagged "jump", is not a keyframe, and the next frames (back on the path) track from
  // the constant-velocity guess. Off: no frame is a jump.
  const testing::TestRoom room;
  const SE3 step(SO3::Exp(Eigen::Vector3d(0.0, 3.0 * M_PI / 180.0, 0.0)), Eigen::Vector3d::Zero());
  cv::Mat bad = room.Render(SmallCamera(), TruePose(kLossFrame) * step);
  cv::Mat noise(bad.size(), bad.type());
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 12.0);
  bad += noise;
  for (const bool on : {false, true}) {
    VisualOdometryOptions opt = SmallOptions();  // off: the defaults (0)
    if (on) {
      opt.jump_rmse_ratio = 1.4;
      opt.jump_rotation_deg = 2.5;
    }
    VisualOdometry vo(SmallCamera(), opt);
    FeedRoomWith(&vo, bad);
    const std::vector<FrameOutput>& f = vo.frames();
    const FrameOutput& j = f[kLossFrame];
    std::printf("jump rule %s: frame %d %s keyframe %d rmse %.2f (before %.2f) flags '%s' %s\n", on ? "on" : "off",
                kLossFrame, ToString(j.state), j.is_keyframe, j.tracking.rmse, f[kLossFrame - 1].tracking.rmse,
                j.health.flags.c_str(), j.detail.c_str());
    ASSERT_EQ(j.state, FrameState::kTracked) << j.detail;
    EXPECT_EQ(vo.num_losses(), 0);
    if (!on) {
      EXPECT_EQ(vo.num_jump_frames(), 0);
      EXPECT_EQ(j.health.flags.find("jump"), std::string::npos);
      EXPECT_TRUE(j.is_keyframe) << "without the rule the rotated view is a flow keyframe";
      continue;
    }
    EXPECT_EQ(vo.num_jump_frames(), 1);
    EXPECT_NE(j.health.flags.find("jump"), std::string::npos) << j.health.flags;
    EXPECT_FALSE(j.is_keyframe);
    for (size_t k = kLossFrame + 1; k < f.size(); ++k) {
      EXPECT_EQ(f[k].state, FrameState::kTracked) << k;
      EXPECT_EQ(f[k].health.flags.find("jump"), std::string::npos) << k;
    }
    // The next frame's rotation relative to the frame before the jump matches the truth.
    const SO3 est = f[kLossFrame - 1].T_w_c.rotation().inverse() * f[kLossFrame + 1].T_w_c.rotation();
    const SO3 tru = TruePose(kLossFrame - 1).rotation().inverse() * TruePose(kLossFrame + 1).rotation();
    const double err_deg = (tru.inverse() * est).Log().norm() * 180.0 / M_PI;
    std::printf("frame %d rotation error %.3f deg\n", kLossFrame + 1, err_deg);
    EXPECT_LT(err_deg, 0.3);
  }
}

TEST(VisualOdometryTest, BetterTrackRanksOkThenPlausibleThenRmse) {
  TrackingResult ok_low, ok_high, bad_low;
  ok_low.status = ok_high.status = TrackingStatus::kOk;
  bad_low.status = TrackingStatus::kDiverged;
  ok_low.rmse = 4.0;
  ok_high.rmse = 7.0;
  bad_low.rmse = 2.0;
  // ok beats not ok whatever the RMSE and plausibility.
  EXPECT_TRUE(BetterTrack(ok_high, false, bad_low, true));
  EXPECT_FALSE(BetterTrack(bad_low, true, ok_high, false));
  // Among ok tracks a plausible one beats an implausible one at a lower RMSE (the coarsest
  // level's flattened minima had the lower RMSE).
  EXPECT_TRUE(BetterTrack(ok_high, true, ok_low, false));
  EXPECT_FALSE(BetterTrack(ok_low, false, ok_high, true));
  // Same class: the lower RMSE; a tie keeps the first result (not better).
  EXPECT_TRUE(BetterTrack(ok_low, true, ok_high, true));
  EXPECT_FALSE(BetterTrack(ok_high, true, ok_low, true));
  EXPECT_FALSE(BetterTrack(ok_low, true, ok_low, true));
}

TEST(VisualOdometryTest, PlausibleTrackBoundsRotationFromTheGuessAndGainStep) {
  // Reference and guess at arbitrary poses; the track's pose T_w_cur = T_w_ref T_cur_ref^-1
  // is the guess rotated by `deg` about an arbitrary axis.
  const SE3 T_w_ref(SO3::Exp(Eigen::Vector3d(0.2, -0.4, 0.1)), Eigen::Vector3d(1.0, 2.0, -0.5));
  const SE3 T_w_guess(SO3::Exp(Eigen::Vector3d(0.25, -0.35, 0.12)), Eigen::Vector3d(1.1, 2.0, -0.4));
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.8, 0.5).normalized();
  auto track = [&](double deg, double a) {
    TrackingResult r;
    const SE3 T_w_cur = T_w_guess * SE3(SO3::Exp(axis * deg * M_PI / 180.0), Eigen::Vector3d(0.05, 0.0, 0.0));
    r.T_cur_ref = T_w_cur.inverse() * T_w_ref;
    r.brightness.a = a;
    return r;
  };
  const double a_guess = -0.1;
  EXPECT_TRUE(PlausibleTrack(track(0.0, a_guess), T_w_ref, T_w_guess, a_guess, 1.5, 0.3));
  EXPECT_TRUE(PlausibleTrack(track(1.4, a_guess + 0.29), T_w_ref, T_w_guess, a_guess, 1.5, 0.3));
  EXPECT_FALSE(PlausibleTrack(track(1.6, a_guess), T_w_ref, T_w_guess, a_guess, 1.5, 0.3));
  EXPECT_FALSE(PlausibleTrack(track(0.0, a_guess - 0.31), T_w_ref, T_w_guess, a_guess, 1.5, 0.3));
  EXPECT_FALSE(PlausibleTrack(track(0.0, a_guess + 0.31), T_w_ref, T_w_guess, a_guess, 1.5, 0.3));
}

TEST(VisualOdometryTest, FinerStartsKeepABrightnessStepTracked) {
  // Frame kLossFrame is 1.5x brighter (log gain +0.41, above finer_track_max_gain_step): the
  // track is suspect and redone from finer starts; whichever is kept, the frame and the rest
  // of the sequence track without a loss and the flashed frame's pose matches the truth.
  // Without finer starts nothing is redone.
  cv::Mat bright;
  RoomFrames()[kLossFrame].convertTo(bright, -1, 1.5, 0.0);
  for (const int levels : {0, 2}) {
    VisualOdometryOptions opt = SmallOptions();
    opt.finer_track_levels = levels;
    VisualOdometry vo(SmallCamera(), opt);
    FeedRoomWith(&vo, bright);
    const std::vector<FrameOutput>& f = vo.frames();
    const FrameOutput& j = f[kLossFrame];
    std::printf("finer_track_levels %d: frame %d %s a %.3f rmse %.2f; finer tracks %d, kept %d\n", levels, kLossFrame,
                ToString(j.state), j.tracking.brightness.a, j.tracking.rmse, vo.num_finer_tracks(),
                vo.num_finer_tracks_kept());
    ASSERT_EQ(j.state, FrameState::kTracked) << j.detail;
    EXPECT_EQ(vo.num_losses(), 0);
    EXPECT_GT(j.tracking.brightness.a, 0.3) << "the gain step is tracked, not suppressed";
    if (levels == 0) {
      EXPECT_EQ(vo.num_finer_tracks(), 0);
      continue;
    }
    EXPECT_GE(vo.num_finer_tracks(), 1);
    const SO3 est = f[kLossFrame - 1].T_w_c.rotation().inverse() * j.T_w_c.rotation();
    const SO3 tru = TruePose(kLossFrame - 1).rotation().inverse() * TruePose(kLossFrame).rotation();
    const double err_deg = (tru.inverse() * est).Log().norm() * 180.0 / M_PI;
    std::printf("flashed frame's rotation error %.3f deg\n", err_deg);
    EXPECT_LT(err_deg, 0.3);
    double path = 0;
    EXPECT_LT(ScaleAlignedError(f, 0, static_cast<int>(f.size()) - 1, &path), 0.02);
  }
}

}  // namespace
}  // namespace dvio

namespace dvio {
namespace {

// The activation budget (max_active_points) applies to the window after it slides. With
// the budget filled by the initializer's keyframe, counting the points of the keyframe that
// is about to leave blocked every newer keyframe's converged candidates; when it left, the
// window kept almost no points and tracking was lost (seen on EuRoC-replay MH_02).
TEST(VisualOdometryTest, ActivationBudgetExcludesTheLeavingKeyframe) {
  const testing::TestRoom room;
  const PinholeCamera cam = SmallCamera();
  VisualOdometryOptions opt = SmallOptions();
  opt.window_keyframes = 3;
  opt.max_active_points = 600;  // about what the initializer's keyframe alone holds
  opt.keyframes.max_interval_s = 0.4;  // keyframes often enough to slide the window
  VisualOdometry vo(cam, opt);
  constexpr int kFrames = 70;
  for (int k = 0; k < kFrames; ++k) vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, room.Render(cam, TruePose(k)));
  const std::vector<FrameOutput>& f = vo.frames();
  EXPECT_EQ(vo.num_losses(), 0);
  ASSERT_GT(vo.num_keyframes(), opt.window_keyframes + 2) << "the initial keyframe has left the window";
  int min_active_after_init = 1 << 30;
  for (const FrameOutput& o : f) {
    if (o.state == FrameState::kTracked) min_active_after_init = std::min(min_active_after_init, o.num_active);
  }
  EXPECT_GE(min_active_after_init, opt.max_active_points / 3)
      << "the window never collapses to a few points when a keyframe leaves";
}

// Keyframe dropping (DSO TPAMI 2018 sec. IV-C): the newest keyframe always stays, and a
// keyframe whose points are still in view may outlive newer ones (the distance score keeps
// the window spread around the newest), while FIFO keeps consecutive ids.
TEST(VisualOdometryTest, DsoKeyframeDroppingKeepsTheNewestAndNotOnlyConsecutive) {
  const std::vector<cv::Mat>& frames = RoomFrames();
  for (const bool dso : {true, false}) {
    VisualOdometryOptions opt = SmallOptions();
    opt.window_keyframes = 4;
    opt.keyframes.max_interval_s = 0.2;
    opt.dso_keyframe_dropping = dso;
    VisualOdometry vo(SmallCamera(), opt);
    int gapped = 0, full = 0;
    for (size_t k = 0; k < frames.size(); ++k) {
      vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, frames[k]);
      const std::vector<int> ids = vo.window_keyframe_ids();
      if (ids.empty()) continue;
      EXPECT_EQ(ids.back(), vo.num_keyframes() - 1) << "the newest keyframe is in the window";
      if (static_cast<int>(ids.size()) < opt.window_keyframes) continue;
      ++full;
      if (ids.back() - ids.front() != static_cast<int>(ids.size()) - 1) ++gapped;
    }
    std::printf("%s dropping: %d keyframes, window full on %d frames, non-consecutive on %d\n", dso ? "DSO" : "FIFO",
                vo.num_keyframes(), full, gapped);
    EXPECT_EQ(vo.num_losses(), 0);
    ASSERT_GT(full, 10);
    if (dso) {
      EXPECT_GT(gapped, 0) << "an older keyframe outlived newer ones";
    } else {
      EXPECT_EQ(gapped, 0);
    }
  }
}

// Marginalization in the VO (issue 13): with a small window keyframes leave all the time;
// the prior only ever names window keyframes, points are marginalized to the map, the final
// keyframe poses are accurate, and a loss clears the prior (the new segment has its own
// gauge and scale).
TEST(VisualOdometryTest, MarginalizationPriorStaysOnTheWindowAndIsClearedAtALoss) {
  const std::vector<cv::Mat>& frames = RoomFrames();
  VisualOdometryOptions opt = SmallOptions();
  opt.window_keyframes = 4;
  opt.keyframes.max_interval_s = 0.2;
  ASSERT_TRUE(opt.ba.marginalize);
  VisualOdometry vo(SmallCamera(), opt);
  constexpr int kFrozen = 55;
  int frames_with_prior = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const int ki = static_cast<int>(k);
    vo.AddFrame(static_cast<int64_t>(k) * 50'000'000, ki == kFrozen ? frames[k - 1].clone() : frames[k]);
    if (ki == kFrozen) {
      EXPECT_EQ(vo.frames().back().state, FrameState::kLost);
      EXPECT_EQ(vo.prior(), nullptr) << "a loss clears the prior";
    }
    if (!vo.prior()) continue;
    ++frames_with_prior;
    const std::vector<int> ids = vo.window_keyframe_ids();
    for (const Key& key : vo.prior()->keys()) {
      EXPECT_NE(std::find(ids.begin(), ids.end(), static_cast<int>(key.index())), ids.end())
          << "prior names keyframe " << key.index() << " outside the window at frame " << k;
    }
  }
  EXPECT_EQ(vo.num_losses(), 1);
  EXPECT_GT(frames_with_prior, 15);
  EXPECT_GT(vo.num_marginalized_points(), 300);
  // Final keyframe poses of the first segment against the truth (positions relative to
  // the first keyframe, best scale).
  std::vector<Eigen::Vector3d> est, tru;
  const std::vector<KeyframePose> kfs = vo.KeyframePoses();
  const SE3 E0 = kfs.front().T_w_c.inverse(), T0 = TruePose(static_cast<int>(kfs.front().frame)).inverse();
  for (const KeyframePose& k : kfs) {
    if (static_cast<int>(k.frame) >= kFrozen) break;
    est.push_back((E0 * k.T_w_c).translation());
    tru.push_back((T0 * TruePose(static_cast<int>(k.frame))).translation());
  }
  ASSERT_GT(est.size(), 8u);
  double num = 0, den = 0, err = 0, path = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    num += est[i].dot(tru[i]);
    den += est[i].squaredNorm();
  }
  for (size_t i = 0; i < est.size(); ++i) {
    err += (num / den * est[i] - tru[i]).squaredNorm();
    if (i > 0) path += (tru[i] - tru[i - 1]).norm();
  }
  const double rel = std::sqrt(err / est.size()) / path;
  std::printf("final keyframe poses: %zu keyframes, scale-aligned RMS %.3f%% of %.2f m; marginalized %d, dropped %d\n",
              est.size(), 100 * rel, path, vo.num_marginalized_points(), vo.num_dropped_points());
  EXPECT_LT(rel, 0.02);
}

}  // namespace
}  // namespace dvio
