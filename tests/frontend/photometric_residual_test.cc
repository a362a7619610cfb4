// Jacobian checks of the photometric residual (frontend/photometric_residual.h) with
// respect to pose, brightness and inverse depth, by central differences; the conversion
// to the graph convention (right perturbation) of T_cur_ref and T_ref_cur; and the
// factored Jacobian of the tracker against per-pixel evaluation.
#include "dvio/frontend/photometric_residual.h"

#include <gtest/gtest.h>

#include <random>

#include "dvio/frontend/coarse_tracker.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

using testing::AnalyticSampler;

SE3 LeftRetract(const SE3& T, const Eigen::Matrix<double, 6, 1>& xi) {
  return SE3(SO3::Exp(xi.head<3>()), xi.tail<3>()) * T;
}

struct Case {
  SE3 T_cur_ref;
  Eigen::Vector2d u_ref, offset;
  double idepth, ref_intensity;
  AffineBrightness ab;
};

std::vector<Case> RandomCases(int n) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Case> cases;
  while (static_cast<int>(cases.size()) < n) {
    Case c;
    c.T_cur_ref = SE3(SO3::Exp(0.1 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                      0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    c.u_ref = Eigen::Vector2d(376 + 250 * u(rng), 240 + 150 * u(rng));
    c.offset = Eigen::Vector2d(kResidualPattern[cases.size() % 8][0], kResidualPattern[cases.size() % 8][1]);
    c.idepth = 0.5 + 0.4 * u(rng);
    c.ref_intensity = 128 + 100 * u(rng);  // large residuals included
    c.ab = {0.3 * u(rng), 20 * u(rng)};
    double r;
    if (EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), c.T_cur_ref, c.u_ref,
                                    c.idepth, c.offset, c.ref_intensity, c.ab, &r)) {
      cases.push_back(c);
    }
  }
  return cases;
}

double Res(const Case& c, const SE3& T, double idepth, const AffineBrightness& ab) {
  double r = std::nan("");
  EXPECT_TRUE(EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), T, c.u_ref, idepth,
                                          c.offset, c.ref_intensity, ab, &r));
  return r;
}

TEST(PhotometricResidualTest, JacobiansMatchCentralDifferences) {
  const PinholeCamera cam = testing::TestPinhole();
  for (const Case& c : RandomCases(50)) {
    double r;
    PhotometricJacobian J;
    ASSERT_TRUE(EvaluatePhotometricResidual(AnalyticSampler{}, cam, c.T_cur_ref, c.u_ref, c.idepth,
                                            c.offset, c.ref_intensity, c.ab, &r, &J));
    const double h = 1e-6;
    Eigen::Matrix<double, 1, 6> num_left, num_right, num_refcur;
    for (int i = 0; i < 6; ++i) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d[i] = h;
      num_left[i] = (Res(c, LeftRetract(c.T_cur_ref, d), c.idepth, c.ab) -
                     Res(c, LeftRetract(c.T_cur_ref, -d), c.idepth, c.ab)) / (2 * h);
      num_right[i] = (Res(c, c.T_cur_ref.Retract(d), c.idepth, c.ab) -
                      Res(c, c.T_cur_ref.Retract(-d), c.idepth, c.ab)) / (2 * h);
      const SE3 T_ref_cur = c.T_cur_ref.inverse();
      num_refcur[i] = (Res(c, T_ref_cur.Retract(d).inverse(), c.idepth, c.ab) -
                       Res(c, T_ref_cur.Retract(-d).inverse(), c.idepth, c.ab)) / (2 * h);
    }
    const double scale = 1.0 + J.d_res_d_xi.norm();
    EXPECT_LT((J.d_res_d_xi - num_left).norm(), 1e-5 * scale) << J.d_res_d_xi << "\n" << num_left;
    // Boundary conversion to the graph convention.
    const Eigen::Matrix<double, 1, 6> right = J.d_res_d_xi * LeftFromRight(c.T_cur_ref);
    EXPECT_LT((right - num_right).norm(), 1e-5 * scale) << right << "\n" << num_right;
    // T_ref_cur: xi_left = -xi_right.
    EXPECT_LT((-J.d_res_d_xi - num_refcur).norm(), 1e-5 * scale);
    // Information conversions agree with J^T J of the numeric Jacobians.
    const Matrix6d info_left = J.d_res_d_xi.transpose() * J.d_res_d_xi;
    EXPECT_LT((InformationRightOfCurRef(c.T_cur_ref, info_left) - num_right.transpose() * num_right).norm(),
              1e-4 * scale * scale);
    EXPECT_LT((InformationRightOfRefCur(c.T_cur_ref, info_left) - num_refcur.transpose() * num_refcur).norm(),
              1e-4 * scale * scale);
    // Brightness.
    const double na = (Res(c, c.T_cur_ref, c.idepth, {c.ab.a + h, c.ab.b}) -
                       Res(c, c.T_cur_ref, c.idepth, {c.ab.a - h, c.ab.b})) / (2 * h);
    const double nb = (Res(c, c.T_cur_ref, c.idepth, {c.ab.a, c.ab.b + h}) -
                       Res(c, c.T_cur_ref, c.idepth, {c.ab.a, c.ab.b - h})) / (2 * h);
    EXPECT_NEAR(J.d_res_d_ab[0], na, 1e-5 * (1 + std::abs(na)));
    EXPECT_NEAR(J.d_res_d_ab[1], nb, 1e-6);
    // Inverse depth.
    const double ni = (Res(c, c.T_cur_ref, c.idepth + h, c.ab) - Res(c, c.T_cur_ref, c.idepth - h, c.ab)) / (2 * h);
    EXPECT_NEAR(J.d_res_d_idepth, ni, 1e-5 * (1 + std::abs(ni)));
  }
}

TEST(PhotometricResidualTest, WrongConversionIsDetected) {
  // The unconverted left Jacobian differs from the right one (the check above can fail).
  const Case c = RandomCases(1)[0];
  double r;
  PhotometricJacobian J;
  ASSERT_TRUE(EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), c.T_cur_ref, c.u_ref,
                                          c.idepth, c.offset, c.ref_intensity, c.ab, &r, &J));
  EXPECT_GT((J.d_res_d_xi * LeftFromRight(c.T_cur_ref) - J.d_res_d_xi).norm(), 1e-3 * J.d_res_d_xi.norm());
}

TEST(PhotometricResidualTest, TrackerSystemEqualsPerPixelAssembly) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_ref(SO3(), Eigen::Vector3d(0, 0, 0));
  const SE3 T_w_cur(SO3::Exp(Eigen::Vector3d(0.01, -0.02, 0.005)), Eigen::Vector3d(0.05, 0.02, 0.1));
  cv::Mat depth;
  const ImagePyramid ref(room.Render(cam, T_w_ref, &depth), 5);
  const ImagePyramid cur(room.Render(cam, T_w_cur), 5);
  std::vector<ReferencePoint> pts;
  for (int y = 20; y < 460; y += 23)
    for (int x = 20; x < 730; x += 29) pts.push_back({Eigen::Vector2d(x, y), 1.0 / depth.at<float>(y, x), 1.0});
  CoarseTrackerOptions opt;
  CoarseTracker tracker(opt);
  tracker.SetReference(ref, cam, pts);
  const SE3 T = T_w_cur.inverse() * T_w_ref;
  const AffineBrightness ab{0.05, -3.0};
  Eigen::Matrix<double, 8, 8> H;
  Eigen::Matrix<double, 8, 1> g;
  int n, n_out;
  tracker.Linearize(cur, 0, T, ab, 1e9, &H, &g, &n, &n_out);
  Eigen::Matrix<double, 8, 8> H2 = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> g2 = Eigen::Matrix<double, 8, 1>::Zero();
  int n2 = 0;
  const LevelSampler sampler{cur.level(0)};
  for (const ReferencePoint& p : pts) {
    Eigen::Vector2d u;
    const Eigen::Vector3d ray((p.pixel.x() - cam.cx()) / cam.fx(), (p.pixel.y() - cam.cy()) / cam.fy(), 1);
    if (!ProjectReferencePoint(cam, T, ray, p.idepth, &u) || !sampler.Inside(u, kPatternRadius + 1)) continue;
    for (const auto& o : kResidualPattern) {
      const Eigen::Vector2d off(o[0], o[1]);
      const double Iref = ref.level(0).InterpolateIntensity(static_cast<float>(p.pixel.x() + o[0]),
                                                            static_cast<float>(p.pixel.y() + o[1]));
      double r;
      PhotometricJacobian J;
      ASSERT_TRUE(EvaluatePhotometricResidual(sampler, cam, T, p.pixel, p.idepth, off, Iref, ab, &r, &J));
      Eigen::Matrix<double, 8, 1> j;
      j << J.d_res_d_xi.transpose(), J.d_res_d_ab.transpose();
      const double w = std::abs(r) <= opt.huber_threshold ? 1.0 : opt.huber_threshold / std::abs(r);
      H2 += w * j * j.transpose();
      g2 += w * r * j;
      ++n2;
    }
  }
  EXPECT_EQ(n, n2);
  EXPECT_GT(n, 1000);
  EXPECT_LT((H - H2).norm(), 1e-4 * H.norm());
  EXPECT_LT((g - g2).norm(), 1e-4 * g.norm());
}

}  // namespace
}  // namespace dvio
