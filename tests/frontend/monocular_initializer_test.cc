// Monocular initialization (frontend/monocular_initializer.h) on rendered frames: succeeds
// once there is parallax, recovers the motion direction and the depths up to scale; fails
// clearly without motion.
#include "dvio/frontend/monocular_initializer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

TEST(MonocularInitializerTest, RecoversStructureUpToScale) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_0(SO3::Exp(Eigen::Vector3d(0.0, 0.1, 0.0)), Eigen::Vector3d(0.0, 0.0, 0.5));
  cv::Mat depth;
  MonocularInitializer init;
  ASSERT_TRUE(init.SetFirstFrame(ImagePyramid(room.Render(cam, T_w_0, &depth), 5), cam));
  SE3 T_w_k;
  int k = 0;
  while (init.state() == MonocularInitializer::State::kNeedMore && k < 40) {
    ++k;
    T_w_k = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.002 * k, 0.001 * k)), Eigen::Vector3d(0.02 * k, 0.004 * k, 0.005 * k));
    init.AddFrame(ImagePyramid(room.Render(cam, T_w_k), 5));
  }
  ASSERT_EQ(init.state(), MonocularInitializer::State::kSuccess) << init.message();
  std::printf("%s\n", init.message().c_str());
  const SE3 truth = T_w_k.inverse() * T_w_0;
  const SE3& est = init.T_cur_first();
  const double rot_err_deg = (est.rotation().inverse() * truth.rotation()).Log().norm() * 180 / M_PI;
  const double dir_err_deg = std::acos(std::clamp(est.translation().normalized().dot(truth.translation().normalized()), -1.0, 1.0)) * 180 / M_PI;
  EXPECT_LT(rot_err_deg, 0.2);
  EXPECT_LT(dir_err_deg, 2.0);
  const std::vector<ReferencePoint> pts = init.points();
  ASSERT_GT(pts.size(), 300u);
  // Scale: estimated idepth * s = true idepth with s from the medians.
  std::vector<double> ratio;
  for (const ReferencePoint& p : pts) ratio.push_back((1.0 / depth.at<float>(static_cast<int>(p.pixel.y()), static_cast<int>(p.pixel.x()))) / p.idepth);
  std::vector<double> sorted = ratio;
  std::sort(sorted.begin(), sorted.end());
  const double s = sorted[sorted.size() / 2];
  std::vector<double> rel;
  for (double r : ratio) rel.push_back(std::abs(r / s - 1.0));
  std::sort(rel.begin(), rel.end());
  std::printf("init: %zu points, median rel idepth err %.4f, p90 %.4f, rot err %.3f deg, dir err %.3f deg\n",
              pts.size(), rel[rel.size() / 2], rel[rel.size() * 9 / 10], rot_err_deg, dir_err_deg);
  EXPECT_LT(rel[rel.size() / 2], 0.03);
  EXPECT_LT(rel[rel.size() * 9 / 10], 0.15);
  // Translation scale consistent with the depth scale: |t_est| / s = |t_true|.
  EXPECT_NEAR(est.translation().norm() / s, truth.translation().norm(), 0.05 * truth.translation().norm());
}

// A fast start along a direction far from every axis (sideways-backward, as on a
// floor-dominated MH_02-replay start): 3.3 cm per frame snaps on the first frame, where the
// translation direction is decided by the restarts. Coverage, not a regression test for
// the 26 restart directions: in this room six axis restarts also find it; the start that
// needed 26 is the MH_02-replay segment from 80 s (dvio bench, see docs/DESIGN.md).
TEST(MonocularInitializerTest, FastDiagonalStartFindsTheDirection) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_0(SO3::Exp(Eigen::Vector3d(0.0, 0.1, 0.0)), Eigen::Vector3d(0.0, 0.0, 1.0));
  const Eigen::Vector3d dir = Eigen::Vector3d(0.84, 0.11, -0.54).normalized();
  MonocularInitializer init;
  ASSERT_TRUE(init.SetFirstFrame(ImagePyramid(room.Render(cam, T_w_0), 5), cam));
  SE3 T_w_k;
  for (int k = 1; k <= 30 && init.state() == MonocularInitializer::State::kNeedMore; ++k) {
    T_w_k = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.0015 * k, 0.0005 * k)), 0.033 * k * dir);
    init.AddFrame(ImagePyramid(room.Render(cam, T_w_k), 5));
  }
  ASSERT_EQ(init.state(), MonocularInitializer::State::kSuccess) << init.message();
  const SE3 truth = T_w_k.inverse() * T_w_0;
  const SE3& est = init.T_cur_first();
  const double rot_err_deg = (est.rotation().inverse() * truth.rotation()).Log().norm() * 180 / M_PI;
  const double dir_err_deg = std::acos(std::clamp(est.translation().normalized().dot(truth.translation().normalized()), -1.0, 1.0)) * 180 / M_PI;
  std::printf("fast diagonal start: %s, rot err %.3f deg, dir err %.2f deg\n", init.message().c_str(), rot_err_deg, dir_err_deg);
  EXPECT_LT(rot_err_deg, 0.3);
  EXPECT_LT(dir_err_deg, 3.0);
}

// A pure rotation (7 degrees about the camera's y axis over 35 frames, depths 1..5 m) has
// no parallax: the direct fit with free inverse depths can mimic it with a translation
// (the rotation-translation ambiguity), which the alpha regularizer must prevent.
// cached_evaluate (frame 0's rays and intensities per level, the written-out rank update)
// against the original per-evaluation path: the normal equations at every level and a
// whole initialization (restarts included) must give the same bits.
TEST(MonocularInitializerTest, CachedEvaluateGivesTheOriginalBits) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_0(SO3::Exp(Eigen::Vector3d(0.0, 0.1, 0.0)), Eigen::Vector3d(0.0, 0.0, 0.5));
  // The defaults (with initializer.avx2_accumulate: a point's residual terms and its H, g,
  // H_xr updates in AVX2 lanes where the CPU has them) and cached_evaluate with the scalar
  // residual loop and the 2-double columns.
  for (bool lanes : {true, false}) {
    SCOPED_TRACE(lanes ? "avx2_accumulate" : "2-double columns");
    MonocularInitializerOptions fast_options, ref_options;
    ref_options.cached_evaluate = false;
    fast_options.avx2_accumulate = lanes;
    ASSERT_TRUE(MonocularInitializerOptions().cached_evaluate &&
                MonocularInitializerOptions().avx2_accumulate);
    MonocularInitializer fast(fast_options), ref(ref_options);
    const ImagePyramid first(room.Render(cam, T_w_0), 5);
    ASSERT_TRUE(fast.SetFirstFrame(first, cam));
    ASSERT_TRUE(ref.SetFirstFrame(first, cam));
    auto same_bits = [](const auto& a, const auto& b) {
      return a.size() == b.size() &&
             std::memcmp(a.data(), b.data(), sizeof(*a.data()) * a.size()) == 0;
    };
    // Normal equations at a moved pose with spread inverse depths (some points out of view at
    // the far pose, Huber and outlier branches both reached on the rendered room).
    const ImagePyramid moved(
        room.Render(cam, T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.01, 0.02, 0.0)),
                                     Eigen::Vector3d(0.06, 0.01, 0.02))),
        5);
    std::vector<double> idepths(fast.candidate_pixels().size());
    for (size_t i = 0; i < idepths.size(); ++i)
      idepths[i] = 0.5 + 0.001 * static_cast<double>(i % 997);
    const std::vector<SE3> poses = {
        SE3(), SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.01, 0.0)), Eigen::Vector3d(-0.05, 0.0, 0.01)),
        SE3(SO3::Exp(Eigen::Vector3d(0.05, -0.04, 0.02)), Eigen::Vector3d(0.3, 0.1, -0.2))};
    int compared = 0;
    for (int level = 0; level < 4; ++level) {
      for (const SE3& T : poses) {
        Eigen::Matrix<double, 8, 8> H_f, H_r;
        Eigen::Matrix<double, 8, 1> g_f, g_r8;
        std::vector<Eigen::Matrix<double, 8, 1>> xr_f, xr_r;
        std::vector<double> rr_f, rr_r, gr_f, gr_r;
        const AffineBrightness ab{0.05, -2.0};
        const double e_f =
            fast.LinearizeAt(moved, level, T, ab, idepths, &H_f, &g_f, &xr_f, &rr_f, &gr_f);
        const double e_r =
            ref.LinearizeAt(moved, level, T, ab, idepths, &H_r, &g_r8, &xr_r, &rr_r, &gr_r);
        ASSERT_EQ(std::memcmp(&e_f, &e_r, sizeof(double)), 0) << "level " << level;
        EXPECT_EQ(std::memcmp(H_f.data(), H_r.data(), sizeof(double) * 64), 0) << "level " << level;
        EXPECT_EQ(std::memcmp(g_f.data(), g_r8.data(), sizeof(double) * 8), 0) << "level " << level;
        EXPECT_TRUE(same_bits(xr_f, xr_r) && same_bits(rr_f, rr_r) && same_bits(gr_f, gr_r))
            << "level " << level;
        EXPECT_GT(H_f.norm(), 0.0);
        ++compared;
      }
    }
    EXPECT_EQ(compared, 12);
    // A whole initialization: every frame's state and the result.
    for (int k = 1; k <= 40 && fast.state() == MonocularInitializer::State::kNeedMore; ++k) {
      const SE3 T_w_k = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.002 * k, 0.001 * k)),
                                    Eigen::Vector3d(0.02 * k, 0.004 * k, 0.005 * k));
      const ImagePyramid frame(room.Render(cam, T_w_k), 5);
      ASSERT_EQ(fast.AddFrame(frame), ref.AddFrame(frame)) << "frame " << k;
      const Eigen::Vector3d t_f = fast.T_cur_first().translation(),
                            t_r = ref.T_cur_first().translation();
      ASSERT_EQ(std::memcmp(t_f.data(), t_r.data(), sizeof(double) * 3), 0) << "frame " << k;
      ASSERT_TRUE(same_bits(fast.candidate_idepths(), ref.candidate_idepths())) << "frame " << k;
    }
    ASSERT_EQ(fast.state(), MonocularInitializer::State::kSuccess) << fast.message();
    const Eigen::Vector4d q_f = fast.T_cur_first().rotation().quaternion().coeffs();
    const Eigen::Vector4d q_r = ref.T_cur_first().rotation().quaternion().coeffs();
    EXPECT_EQ(std::memcmp(q_f.data(), q_r.data(), sizeof(double) * 4), 0);
  }
}

TEST(MonocularInitializerTest, PureRotationDoesNotInitialize) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_0(SO3::Exp(Eigen::Vector3d(0.0, 0.1, 0.0)), Eigen::Vector3d(0.0, 0.0, 0.5));
  MonocularInitializerOptions opt;
  opt.max_frames = 35;
  MonocularInitializer init(opt);
  ASSERT_TRUE(init.SetFirstFrame(ImagePyramid(room.Render(cam, T_w_0), 5), cam));
  double max_rot_err_deg = 0.0;
  for (int k = 1; k <= 35 && init.state() == MonocularInitializer::State::kNeedMore; ++k) {
    const SE3 T_w_k = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.0003 * k, 0.0035 * k, 0.0)), Eigen::Vector3d::Zero());
    init.AddFrame(ImagePyramid(room.Render(cam, T_w_k), 5));
    const SE3 truth = T_w_k.inverse() * T_w_0;
    max_rot_err_deg = std::max(max_rot_err_deg,
                               (init.T_cur_first().rotation().inverse() * truth.rotation()).Log().norm() * 180 / M_PI);
  }
  std::printf("pure rotation: %s, max rotation error %.3f deg\n", init.message().c_str(), max_rot_err_deg);
  EXPECT_NE(init.state(), MonocularInitializer::State::kSuccess) << init.message();
  EXPECT_FALSE(init.snapped());
  EXPECT_LT(max_rot_err_deg, 0.2) << "the motion is explained by rotation";
}

TEST(MonocularInitializerTest, NoMotionNeverSucceedsAndSaysWhy) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  MonocularInitializerOptions opt;
  opt.max_frames = 5;
  MonocularInitializer init(opt);
  const cv::Mat img = room.Render(cam, SE3());
  ASSERT_TRUE(init.SetFirstFrame(ImagePyramid(img, 5), cam));
  for (int i = 0; i < 5; ++i) init.AddFrame(ImagePyramid(img, 5));
  EXPECT_EQ(init.state(), MonocularInitializer::State::kFailed);
  EXPECT_NE(init.message().find("parallax"), std::string::npos) << init.message();
  EXPECT_FALSE(init.SetFirstFrame(ImagePyramid(cv::Mat(480, 752, CV_32F, cv::Scalar(0)), 5), cam));
}

}  // namespace
}  // namespace dvio

namespace dvio {
namespace {

}  // namespace
}  // namespace dvio
