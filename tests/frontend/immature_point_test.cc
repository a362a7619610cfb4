// Depth filter (frontend/immature_point.h) on noise-free rendered frames: the inverse-depth
// interval converges to the rendered depth and contains it.
#include "dvio/frontend/immature_point.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "dvio/frontend/pixel_selector.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

// immature.simd = auto (pattern pixels as lanes) gives the original loop's bits: the same
// status, interval and quality for every point over traces with a brightness change, the
// points near the border included (the out-of-image branch).
TEST(ImmaturePointTest, BatchedSearchEnergyEqualsTheOriginalLoop) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_h(SO3::Exp(Eigen::Vector3d(0.02, -0.05, 0.01)), Eigen::Vector3d(0.1, 0.0, 0.2));
  const ImagePyramid host(room.Render(cam, T_w_h), 3);
  std::vector<ImmaturePoint> a, b;
  for (const SelectedPixel& p : PixelSelector().Select(host, 1500)) {
    if (p.x < 3 || p.y < 3 || p.x > cam.width() - 4 || p.y > cam.height() - 4) continue;
    a.emplace_back(host.level(0), Eigen::Vector2d(p.x, p.y));
  }
  b = a;
  ImmaturePointOptions off;
  off.simd = SimdMode::kOff;
  const ImmaturePointOptions on;
  int traced = 0, out_of_bounds = 0;
  for (int k = 1; k <= 4; ++k) {
    const SE3 T_w_f = T_w_h * SE3(SO3::Exp(Eigen::Vector3d(0.003 * k, 0.006 * k, 0.0)),
                                  Eigen::Vector3d(0.03 * k, 0.01 * k, 0.01 * k));
    const ImagePyramid frame(room.Render(cam, T_w_f) * std::exp(0.03 * k) + k, 1);
    const SE3 T_f_h = T_w_f.inverse() * T_w_h;
    const AffineBrightness ab{0.03 * k, static_cast<double>(k)};
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i].ShouldDelete()) continue;
      const ImmatureStatus sa = a[i].TraceOn(frame.level(0), cam, T_f_h, ab, off);
      const ImmatureStatus sb = b[i].TraceOn(frame.level(0), cam, T_f_h, ab, on);
      ASSERT_EQ(sa, sb) << "point " << i;
      ASSERT_EQ(a[i].idepth_min(), b[i].idepth_min()) << "point " << i;
      ASSERT_EQ(a[i].idepth_max(), b[i].idepth_max()) << "point " << i;
      ASSERT_EQ(a[i].quality(), b[i].quality()) << "point " << i;
      ++traced;
      out_of_bounds += sa == ImmatureStatus::kOutOfBounds;
    }
  }
  EXPECT_GT(traced, 2000);
  EXPECT_GT(out_of_bounds, 0);
}

TEST(ImmaturePointTest, ConvergesToRenderedDepth) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_h(SO3::Exp(Eigen::Vector3d(0.02, -0.05, 0.01)), Eigen::Vector3d(0.1, 0.0, 0.2));
  cv::Mat depth;
  const ImagePyramid host(room.Render(cam, T_w_h, &depth), 1);
  std::vector<ImmaturePoint> points;
  std::vector<double> true_idepth;
  for (const SelectedPixel& p : PixelSelector().Select(ImagePyramid(room.Render(cam, T_w_h), 3), 1000)) {
    if (p.x < 8 || p.y < 8 || p.x > cam.width() - 9 || p.y > cam.height() - 9) continue;
    points.emplace_back(host.level(0), Eigen::Vector2d(p.x, p.y));
    true_idepth.push_back(1.0 / depth.at<float>(p.y, p.x));
  }
  ASSERT_GT(points.size(), 500u);
  const ImmaturePointOptions options;
  // Frames moving sideways and forward, slightly rotating; brightness changes a little.
  for (int k = 1; k <= 8; ++k) {
    const SE3 T_w_f = T_w_h * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.004 * k, 0.0)),
                                  Eigen::Vector3d(0.025 * k, 0.005 * k, 0.01 * k));
    const double gain = std::exp(0.02 * k), offset = 2.0 * k;
    const ImagePyramid frame(room.Render(cam, T_w_f) * gain + offset, 1);
    const SE3 T_f_h = T_w_f.inverse() * T_w_h;
    for (ImmaturePoint& p : points) {
      if (p.ShouldDelete()) continue;
      p.TraceOn(frame.level(0), cam, T_f_h, {std::log(gain), offset}, options);
    }
  }
  int good = 0, contained = 0, activatable = 0;
  std::vector<double> rel_err;
  for (size_t i = 0; i < points.size(); ++i) {
    const ImmaturePoint& p = points[i];
    if (p.last_status() != ImmatureStatus::kGood && p.last_status() != ImmatureStatus::kSkipped) continue;
    if (!p.has_upper_bound()) continue;
    ++good;
    if (true_idepth[i] >= p.idepth_min() - 1e-9 && true_idepth[i] <= p.idepth_max() + 1e-9) ++contained;
    rel_err.push_back(std::abs(p.idepth() - true_idepth[i]) / true_idepth[i]);
    if (p.CanActivate(options)) ++activatable;
  }
  ASSERT_GT(good, 0.7 * points.size());
  std::sort(rel_err.begin(), rel_err.end());
  const double median = rel_err[rel_err.size() / 2], p90 = rel_err[rel_err.size() * 9 / 10];
  std::printf("depth filter: %zu points, %d good, %.1f%% contain truth, median rel err %.4f, p90 %.4f, %d activatable\n",
              points.size(), good, 100.0 * contained / good, median, p90, activatable);
  EXPECT_GT(contained, 0.85 * good);
  EXPECT_LT(median, 0.02);
  EXPECT_LT(p90, 0.1);
  EXPECT_GT(activatable, 0.5 * good);
}

TEST(ImmaturePointTest, OutOfBoundsAndNoParallax) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_h;
  const ImagePyramid host(room.Render(cam, T_w_h), 1);
  // A point near the left border, frame rotated so it leaves the image.
  ImmaturePoint p(host.level(0), Eigen::Vector2d(20, 240));
  const SE3 T_w_f(SO3::Exp(Eigen::Vector3d(0, 0.3, 0)), Eigen::Vector3d::Zero());
  const ImagePyramid frame(room.Render(cam, T_w_f), 1);
  EXPECT_EQ(p.TraceOn(frame.level(0), cam, T_w_f.inverse() * T_w_h, {}, {}), ImmatureStatus::kOutOfBounds);
  EXPECT_TRUE(p.ShouldDelete());
  // Pure rotation: no parallax, the interval stays unbounded.
  ImmaturePoint q(host.level(0), Eigen::Vector2d(376, 240));
  const SE3 T_w_r(SO3::Exp(Eigen::Vector3d(0, 0.02, 0)), Eigen::Vector3d::Zero());
  const ImagePyramid rot(room.Render(cam, T_w_r), 1);
  EXPECT_EQ(q.TraceOn(rot.level(0), cam, T_w_r.inverse() * T_w_h, {}, {}), ImmatureStatus::kBadCondition);
  EXPECT_FALSE(q.has_upper_bound());
  EXPECT_FALSE(q.CanActivate({}));
}

}  // namespace
}  // namespace dvio
