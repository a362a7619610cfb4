// Renderer checks: the photometric warp consistency of issue 5 (two noise-free frames
// warped into each other with the true depth and pose agree to < 2 gray levels mean
// absolute difference where both see the same surface), depth against a known plane,
// thread-count independence, sensor noise, mipmap filtering.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "dvio/synth/renderer.h"
#include "dvio/synth/scene.h"
#include "dvio/synth/texture.h"
#include "dvio/synth/trajectory.h"

namespace dvio::synth {
namespace {

constexpr int64_t kT0 = 1'403'715'273'262'142'976;

double BilinearAt(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double ax = x - x0, ay = y - y0;
  auto at = [&](int yy, int xx) {
    return img.type() == CV_8U ? static_cast<double>(img.at<uint8_t>(yy, xx))
                               : static_cast<double>(img.at<float>(yy, xx));
  };
  return (1 - ay) * ((1 - ax) * at(y0, x0) + ax * at(y0, x0 + 1)) +
         ay * ((1 - ax) * at(y0 + 1, x0) + ax * at(y0 + 1, x0 + 1));
}

struct WarpStats {
  double mad = 0.0;
  int count = 0;
};

// Warps every pixel of frame a into frame b with a's depth and the relative pose; keeps
// pixels whose predicted depth matches b's depth map within 1% (same surface, visible).
WarpStats Warp(const CameraModel& camera, const RenderedFrame& a, const SE3& T_w_a,
               const RenderedFrame& b, const SE3& T_w_b) {
  const SE3 T_b_a = T_w_b.inverse() * T_w_a;
  WarpStats stats;
  double sum = 0.0;
  for (int y = 0; y < camera.height(); ++y) {
    for (int x = 0; x < camera.width(); ++x) {
      const float z = a.depth.at<float>(y, x);
      if (z <= 0.0f || x < 1 || y < 1 || x + 1 >= camera.width() || y + 1 >= camera.height()) continue;
      // Same surface around the pixel (no depth discontinuity inside its footprint, where
      // anti-aliasing mixes two surfaces): second differences of depth are tiny on a plane.
      const float zx = a.depth.at<float>(y, x - 1) + a.depth.at<float>(y, x + 1) - 2 * z;
      const float zy = a.depth.at<float>(y - 1, x) + a.depth.at<float>(y + 1, x) - 2 * z;
      if (std::abs(zx) > 0.01f * z || std::abs(zy) > 0.01f * z) continue;
      Eigen::Vector3d bearing;
      if (!camera.Unproject(Eigen::Vector2d(x, y), &bearing)) continue;
      const Eigen::Vector3d p_b = T_b_a * Eigen::Vector3d(bearing * (z / bearing.z()));
      Eigen::Vector2d pixel;
      if (!camera.Project(p_b, &pixel) || !camera.InImage(pixel, 2.0)) continue;
      const double z_b = BilinearAt(b.depth, pixel.x(), pixel.y());
      if (std::abs(z_b - p_b.z()) > 0.01 * p_b.z()) continue;
      sum += std::abs(static_cast<double>(a.image.at<uint8_t>(y, x)) -
                      BilinearAt(b.image, pixel.x(), pixel.y()));
      ++stats.count;
    }
  }
  stats.mad = sum / std::max(1, stats.count);
  return stats;
}

RenderOptions NoPhotometricEffects() {
  RenderOptions options;
  options.vignetting = 0.0;
  return options;
}

TEST(Renderer, NoiseFreeFramesWarpIntoEachOtherPhotometrically) {
  const SplineTrajectory flight = MakeProceduralFlight({}, kT0, 10.0);
  auto camera = MakeEuRoCCam0(2);  // 376 x 240 keeps the test fast
  std::vector<Eigen::Vector3d> path;
  for (double t = 0.0; t <= 10.0; t += 0.1) path.push_back(flight.EvaluateSeconds(t).T_w_b.translation());
  auto scene = std::make_shared<Scene>(MakeScene({}, path));
  const Renderer renderer(*camera, scene, NoPhotometricEffects());
  const SE3 T_b_c = EuRoCCam0ToBody();
  for (double t : {3.0, 6.5}) {
    const SE3 T_w_a = flight.EvaluateSeconds(t).T_w_b * T_b_c;
    const SE3 T_w_b = flight.EvaluateSeconds(t + 0.1).T_w_b * T_b_c;  // 2 frames apart
    const RenderedFrame a = renderer.Render(T_w_a);
    const RenderedFrame b = renderer.Render(T_w_b);
    const WarpStats ab = Warp(*camera, a, T_w_a, b, T_w_b);
    const WarpStats ba = Warp(*camera, b, T_w_b, a, T_w_a);
    std::cout << "t " << t << " s: motion "
              << (T_w_a.inverse() * T_w_b).translation().norm() << " m, "
              << (T_w_a.inverse() * T_w_b).rotation().Log().norm() << " rad; a->b MAD " << ab.mad
              << " over " << ab.count << " px, b->a MAD " << ba.mad << " over " << ba.count << "\n";
    EXPECT_GT(ab.count, camera->width() * camera->height() / 3);
    EXPECT_LT(ab.mad, 2.0);
    EXPECT_LT(ba.mad, 2.0);
    if (std::getenv("DVIO_SYNTH_DUMP") != nullptr) {
      cv::imwrite("/tmp/synth_warp_a.png", a.image);
      cv::imwrite("/tmp/synth_warp_b.png", b.image);
    }
  }
}

TEST(Renderer, WarpCheckDetectsAWrongPose) {
  // The same check with a pose off by 2 cm must fail: the consistency test can fail.
  const SplineTrajectory flight = MakeProceduralFlight({}, kT0, 10.0);
  auto camera = MakeEuRoCCam0(2);
  auto scene = std::make_shared<Scene>(MakeScene({}));
  const Renderer renderer(*camera, scene, NoPhotometricEffects());
  const SE3 T_w_a = flight.EvaluateSeconds(3.0).T_w_b * EuRoCCam0ToBody();
  const SE3 T_w_b = flight.EvaluateSeconds(3.2).T_w_b * EuRoCCam0ToBody();
  const SE3 wrong = T_w_b * SE3(SO3(), Eigen::Vector3d(0.02, 0.0, 0.0));
  const WarpStats stats = Warp(*camera, renderer.Render(T_w_a), T_w_a, renderer.Render(T_w_b), wrong);
  EXPECT_GT(stats.mad, 4.0);
}

TEST(Renderer, DepthOfAFloorSeenFromAbove) {
  std::vector<std::shared_ptr<const MipmapTexture>> textures = {
      std::make_shared<MipmapTexture>(ProceduralTexture(128, 1), "p")};
  SceneBox room;
  room.T_w_box = SE3(SO3(), Eigen::Vector3d(0, 0, 2));
  room.half_extent_m = Eigen::Vector3d(5, 5, 2);
  room.inside = true;
  auto scene = std::make_shared<Scene>(std::vector<SceneBox>{room}, std::vector<SceneLight>{}, 1.0, textures);
  PinholeCamera camera(64, 48, 40, 40, 31.5, 23.5);
  const Renderer renderer(camera, scene);
  // Camera 1.5 m above the floor looking straight down (camera z = world -z).
  Eigen::Matrix3d R_w_c;
  R_w_c << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const RenderedFrame frame = renderer.Render(SE3(SO3::FromMatrix(R_w_c), Eigen::Vector3d(0.3, 0.2, 1.5)));
  for (int y = 0; y < 48; y += 7) {
    for (int x = 0; x < 64; x += 9) EXPECT_NEAR(frame.depth.at<float>(y, x), 1.5, 1e-5);
  }
}

TEST(Renderer, ResultDoesNotDependOnThreadCountAndNoiseIsSeeded) {
  auto camera = MakeEuRoCCam0(4);
  auto scene = std::make_shared<Scene>(MakeScene({}));
  RenderOptions one = RenderOptions(), two = RenderOptions();
  one.num_threads = 1;
  two.num_threads = 2;
  const SE3 T_w_c = MakeProceduralFlight({}, kT0, 5.0).EvaluateSeconds(4.0).T_w_b * EuRoCCam0ToBody();
  FrameSettings noisy;
  noisy.sensor_noise = true;
  noisy.seed = 5;
  noisy.frame_index = 3;
  const RenderedFrame a = Renderer(*camera, scene, one).Render(T_w_c, noisy);
  const RenderedFrame b = Renderer(*camera, scene, two).Render(T_w_c, noisy);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  // Noise: about the configured read + shot noise.
  FrameSettings clean;
  const RenderedFrame c = Renderer(*camera, scene, one).Render(T_w_c, clean);
  cv::Mat diff;
  cv::Mat(a.image).convertTo(diff, CV_32F);
  cv::Mat clean_f;
  c.image.convertTo(clean_f, CV_32F);
  diff -= clean_f;
  cv::Scalar mean, stddev;
  cv::meanStdDev(diff, mean, stddev);
  EXPECT_NEAR(mean[0], 0.0, 0.2);
  EXPECT_GT(stddev[0], 1.0);
  EXPECT_LT(stddev[0], 3.0);
  noisy.seed = 6;
  EXPECT_GT(cv::norm(Renderer(*camera, scene, one).Render(T_w_c, noisy).image, a.image, cv::NORM_L1), 0.0);
}

TEST(MipmapTexture, FarAwayCheckerboardAveragesToGray) {
  cv::Mat checker(256, 256, CV_8U);
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) checker.at<uint8_t>(y, x) = ((x / 2 + y / 2) % 2) ? 255 : 0;
  }
  const MipmapTexture texture(checker, "checker");
  // One pixel covers 16 x 16 texels: the filtered value is the mean, not a checker sample.
  for (double u : {10.3, 77.7, 200.1}) {
    EXPECT_NEAR(texture.Sample(u, u * 0.7, Eigen::Vector2d(16, 0), Eigen::Vector2d(0, 16), 4),
                0.5, 0.02);
  }
  // Magnified (footprint below a texel): bilinear at level 0 reproduces the texels.
  EXPECT_NEAR(texture.Sample(0.0, 0.0, Eigen::Vector2d(0.1, 0), Eigen::Vector2d(0, 0.1), 4), 0.0, 1e-6);
  EXPECT_NEAR(texture.Sample(2.0, 0.0, Eigen::Vector2d(0.1, 0), Eigen::Vector2d(0, 0.1), 4), 1.0, 1e-6);
  // Grazing footprint 16 x 1: anisotropic taps keep the minor direction sharp enough.
  EXPECT_EQ(texture.num_levels(), 8);
}

}  // namespace
}  // namespace dvio::synth
