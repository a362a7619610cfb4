// Issue 18: the monocular initializer's own normal equations (its Schur-reduced problem's
// Linearize: 8 frame unknowns + one inverse depth per point) equal the per-pixel assembly
// of the photometric residual's Jacobian (EvaluatePhotometricResidual, checked numerically
// through the library checker in frontend_jacobians_test.cc), as
// PhotometricResidualTest.TrackerSystemEqualsPerPixelAssembly shows for the tracker. On two
// levels, at a perturbed state with a brightness change; data terms only (no priors, no
// outlier cutoff). A flipped brightness column would fail the same tolerance.
#include <gtest/gtest.h>

#include <random>

#include "dvio/frontend/monocular_initializer.h"
#include "dvio/frontend/photometric_residual.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

using Vector8d = Eigen::Matrix<double, 8, 1>;
using Matrix8d = Eigen::Matrix<double, 8, 8>;

TEST(MonocularInitializerSystemTest, EqualsPerPixelAssemblyOfTheResidualJacobian) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_0(SO3::Exp(Eigen::Vector3d(0.0, 0.1, 0.0)), Eigen::Vector3d(0.0, 0.0, 0.5));
  const SE3 T_w_1 = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.004, 0.01, -0.003)), Eigen::Vector3d(0.06, 0.01, 0.02));
  cv::Mat depth;
  const ImagePyramid first(room.Render(cam, T_w_0, &depth), 5), frame(room.Render(cam, T_w_1), 5);
  MonocularInitializerOptions opt;
  opt.num_points = 400;
  opt.idepth_prior_weight = 0.0;  // data terms only
  opt.alpha_weight = 0.0;
  opt.outlier_cutoff = 1e9;
  MonocularInitializer init(opt);
  ASSERT_TRUE(init.SetFirstFrame(first, cam));
  const std::vector<Eigen::Vector2d> pixels = init.candidate_pixels();
  ASSERT_GT(pixels.size(), 200u);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> idepths;
  for (const Eigen::Vector2d& p : pixels) {
    idepths.push_back((1.0 + 0.05 * u(rng)) / depth.at<float>(static_cast<int>(p.y()), static_cast<int>(p.x())));
  }
  const SE3 T = ApplyLeftIncrement(T_w_1.inverse() * T_w_0, Eigen::Matrix<double, 6, 1>(0.002, -0.001, 0.001, 0.005, -0.004, 0.003));
  const AffineBrightness ab{0.05, -3.0};
  for (int level : {0, 2}) {
    SCOPED_TRACE("level " + std::to_string(level));
    Matrix8d H;
    Vector8d g;
    std::vector<Vector8d> H_xr;
    std::vector<double> H_rr, g_r;
    init.LinearizeAt(frame, level, T, ab, idepths, &H, &g, &H_xr, &H_rr, &g_r);
    // The same system from EvaluatePhotometricResidual's Jacobian, pixel by pixel.
    const PinholeCamera cl = cam.AtLevel(level);
    const double s = std::ldexp(1.0, -level);
    const LevelSampler sampler{frame.level(level)};
    Matrix8d H2 = Matrix8d::Zero();
    Vector8d g2 = Vector8d::Zero();
    double worst_point = 0.0;
    int n = 0;
    for (size_t i = 0; i < pixels.size(); ++i) {
      const Eigen::Vector2d u_ref((pixels[i].x() + 0.5) * s - 0.5, (pixels[i].y() + 0.5) * s - 0.5);
      const Eigen::Vector3d ray((u_ref.x() - cl.cx()) / cl.fx(), (u_ref.y() - cl.cy()) / cl.fy(), 1.0);
      Eigen::Vector2d uc;
      if (!ProjectReferencePoint(cl, T, ray, idepths[i], &uc) || !sampler.Inside(uc, kPatternRadius + 1.0)) continue;
      Vector8d hxr = Vector8d::Zero();
      double hrr = 0.0, gr = 0.0;
      for (const auto& o : kResidualPattern) {
        const double Iref = first.level(level).InterpolateIntensity(static_cast<float>(u_ref.x()) + static_cast<float>(o[0]),
                                                                    static_cast<float>(u_ref.y()) + static_cast<float>(o[1]));
        double r;
        PhotometricJacobian J;
        ASSERT_TRUE(EvaluatePhotometricResidual(sampler, cl, T, u_ref, idepths[i], Eigen::Vector2d(o[0], o[1]), Iref, ab,
                                                &r, &J));
        Vector8d j;
        j << J.d_res_d_xi.transpose(), J.d_res_d_ab.transpose();
        const double w = std::abs(r) <= opt.huber_threshold ? 1.0 : opt.huber_threshold / std::abs(r);
        H2 += w * j * j.transpose();
        g2 += w * r * j;
        hxr += w * J.d_res_d_idepth * j;
        hrr += w * J.d_res_d_idepth * J.d_res_d_idepth;
        gr += w * r * J.d_res_d_idepth;
        ++n;
      }
      const double scale = 1.0 + hxr.norm();
      worst_point = std::max({worst_point, (hxr - H_xr[i]).norm() / scale, std::abs(hrr - H_rr[i]) / (1.0 + hrr),
                              std::abs(gr - g_r[i]) / (1.0 + std::abs(gr))});
    }
    EXPECT_GT(n, 1000);
    // Entry by entry, each on its own scale (the brightness entries are 1e-4 of the pose
    // ones: a norm over the whole system would not see them).
    auto worst_entry = [&](const Vector8d& g_test) {
      double worst = 0.0;
      for (int k = 0; k < 8; ++k) {
        worst = std::max(worst, std::abs(g_test[k] - g2[k]) / (std::abs(g2[k]) + 1e-6 * g2.norm()));
        for (int l = 0; l < 8; ++l) {
          worst = std::max(worst, std::abs(H(k, l) - H2(k, l)) / std::sqrt(H2(k, k) * H2(l, l)));
        }
      }
      return worst;
    };
    EXPECT_LT(worst_entry(g), 1e-4);
    EXPECT_LT(worst_point, 1e-4);
    // The check can fail: a flipped brightness column is outside the tolerance.
    Vector8d g_flipped = g;
    g_flipped[7] = -g_flipped[7];
    EXPECT_GT(worst_entry(g_flipped), 1.0);
    std::printf("level %d: %d residuals, worst entry of (H, g) %.2g, worst point block %.2g\n", level, n,
                worst_entry(g), worst_point);
  }
}

}  // namespace
}  // namespace dvio
