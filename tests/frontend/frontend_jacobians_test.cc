// Issue 18: the Jacobians of the photometric residual as the coarse tracker and the monocular
// initializer optimize it, through the library's checker (graph/jacobian_checker.h via
// tests/support/factor_checks.h): central differences through the step application those
// optimizers use (ApplyLeftIncrement on T_cur_ref / T_cur_first, a += da, b += db, and for
// the initializer idepth += d), at random states with large residuals (|r| up to ~200
// intensity units), on a smooth analytic image with its exact gradient. The tracker's 8x8
// system is this Jacobian's assembly (PhotometricResidualTest.TrackerSystemEqualsPerPixelAssembly).
// The checker can fail: the right-perturbation (graph convention) Jacobian in the pose
// block is reported.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dvio/frontend/photometric_residual.h"
#include "tests/frontend/test_scene.h"
#include "tests/support/factor_checks.h"

namespace dvio {
namespace {

using testing::AnalyticSampler;

struct PixelCase {
  SE3 T;                    // the current state T_cur_ref (the step is applied to it)
  Eigen::Vector2d u_ref, offset;
  double ref_intensity = 0;
};

// One pattern pixel's residual r = I_cur(u + offset) - (exp(a) I_ref + b) over the
// optimizer's variables: the pose step xi (T = ApplyLeftIncrement(T, xi), evaluated at xi = 0,
// where d r / d xi is the frontend's left Jacobian), (a, b) and, with kWithIdepth, the inverse
// depth. `wrong_pose_convention`: the right-perturbation Jacobian instead (must fail).
template <bool kWithIdepth>
class FrontendResidualFactor;

template <>
class FrontendResidualFactor<false> : public SizedFactor<1, VectorN<6>, VectorN<2>> {
 public:
  FrontendResidualFactor(const PixelCase& c, double idepth, bool wrong_pose_convention = false)
      : SizedFactor({Key('d', 0), Key('a', 0)}, NoiseModel::Unit(1)), c_(c), idepth_(idepth),
        wrong_(wrong_pose_convention) {}
  std::string Name() const override { return "TrackerPhotometricResidual"; }
  Residual Evaluate(const Eigen::Matrix<double, 6, 1>& xi, const Eigen::Vector2d& ab, Jacobian<VectorN<6>>* J_xi,
                    Jacobian<VectorN<2>>* J_ab) const override {
    PhotometricJacobian J;
    const SE3 T = ApplyLeftIncrement(c_.T, xi);
    Residual r;
    r[0] = std::nan("");
    EXPECT_TRUE(EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), T, c_.u_ref, idepth_,
                                            c_.offset, c_.ref_intensity, {ab[0], ab[1]}, &r[0], &J));
    if (J_xi) *J_xi = wrong_ ? Jacobian<VectorN<6>>(J.d_res_d_xi * LeftFromRight(T)) : J.d_res_d_xi;
    if (J_ab) *J_ab = J.d_res_d_ab;
    return r;
  }

 private:
  PixelCase c_;
  double idepth_;
  bool wrong_;
};

template <>
class FrontendResidualFactor<true> : public SizedFactor<1, VectorN<6>, VectorN<2>, VectorN<1>> {
 public:
  explicit FrontendResidualFactor(const PixelCase& c)
      : SizedFactor({Key('d', 0), Key('a', 0), Key('r', 0)}, NoiseModel::Unit(1)), c_(c) {}
  std::string Name() const override { return "InitializerPhotometricResidual"; }
  Residual Evaluate(const Eigen::Matrix<double, 6, 1>& xi, const Eigen::Vector2d& ab,
                    const Eigen::Matrix<double, 1, 1>& idepth, Jacobian<VectorN<6>>* J_xi,
                    Jacobian<VectorN<2>>* J_ab, Jacobian<VectorN<1>>* J_rho) const override {
    PhotometricJacobian J;
    Residual r;
    r[0] = std::nan("");
    EXPECT_TRUE(EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), ApplyLeftIncrement(c_.T, xi),
                                            c_.u_ref, idepth[0], c_.offset, c_.ref_intensity, {ab[0], ab[1]}, &r[0],
                                            &J));
    if (J_xi) *J_xi = J.d_res_d_xi;
    if (J_ab) *J_ab = J.d_res_d_ab;
    if (J_rho) (*J_rho)(0, 0) = J.d_res_d_idepth;
    return r;
  }

 private:
  PixelCase c_;
};

struct State {
  PixelCase pixel;
  double idepth;
  AffineBrightness ab;
};

// Random states (tracker-sized and initializer-sized motions, pattern offsets, inverse
// depths, brightness) whose pixel stays in the image; reference intensities anywhere in
// [28, 228], so most residuals are large.
std::vector<State> RandomStates(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<State> out;
  while (static_cast<int>(out.size()) < n) {
    State s;
    s.pixel.T = SE3(SO3::Exp(0.1 * Eigen::Vector3d(u(rng), u(rng), u(rng))), 0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    s.pixel.u_ref = Eigen::Vector2d(376 + 250 * u(rng), 240 + 150 * u(rng));
    const int k = static_cast<int>(out.size()) % kPatternSize;
    s.pixel.offset = Eigen::Vector2d(kResidualPattern[k][0], kResidualPattern[k][1]);
    s.pixel.ref_intensity = 128 + 100 * u(rng);
    s.idepth = 0.5 + 0.4 * u(rng);
    s.ab = {0.3 * u(rng), 20 * u(rng)};
    double r;
    if (EvaluatePhotometricResidual(AnalyticSampler{}, testing::TestPinhole(), s.pixel.T, s.pixel.u_ref, s.idepth,
                                    s.pixel.offset, s.pixel.ref_intensity, s.ab, &r)) {
      out.push_back(s);
    }
  }
  return out;
}

Values AtZeroStep(const State& s, bool with_idepth) {
  Values v;
  v.Insert(Key('d', 0), Eigen::Matrix<double, 6, 1>::Zero());
  v.Insert(Key('a', 0), Eigen::Vector2d(s.ab.a, s.ab.b));
  if (with_idepth) v.Insert(Key('r', 0), Eigen::Matrix<double, 1, 1>::Constant(s.idepth));
  return v;
}

TEST(FrontendJacobiansTest, TrackerResidualThroughTheLibraryChecker) {
  double worst = 0.0, max_residual = 0.0;
  for (const State& s : RandomStates(40, 5)) {
    const FrontendResidualFactor<false> f(s.pixel, s.idepth);
    const Values x = AtZeroStep(s, false);
    max_residual = std::max(max_residual, std::abs(f.UnwhitenedResidual(x)[0]));
    // sigma 0: the checker's point is the state itself (xi = 0, see the factor).
    worst = std::max(worst, testing::ExpectJacobiansOk(f, x, 1, 0.0));
  }
  std::printf("tracker residual: worst relative Jacobian error %.3g, max |r| %.1f\n", worst, max_residual);
  EXPECT_GT(max_residual, 100.0);  // large residuals were among the points
}

TEST(FrontendJacobiansTest, InitializerResidualThroughTheLibraryChecker) {
  double worst = 0.0, max_residual = 0.0;
  for (const State& s : RandomStates(40, 7)) {
    const FrontendResidualFactor<true> f(s.pixel);
    const Values x = AtZeroStep(s, true);
    max_residual = std::max(max_residual, std::abs(f.UnwhitenedResidual(x)[0]));
    worst = std::max(worst, testing::ExpectJacobiansOk(f, x, 1, 0.0));
  }
  std::printf("initializer residual: worst relative Jacobian error %.3g, max |r| %.1f\n", worst, max_residual);
  EXPECT_GT(max_residual, 100.0);
}

TEST(FrontendJacobiansTest, RightPerturbationJacobianIsReportedInThePoseBlock) {
  int failed = 0;
  const std::vector<State> states = RandomStates(10, 9);
  for (const State& s : states) {
    const FrontendResidualFactor<false> f(s.pixel, s.idepth, /*wrong_pose_convention=*/true);
    const JacobianCheckReport report = CheckJacobians(f, AtZeroStep(s, false));
    ASSERT_EQ(report.blocks.size(), 2u);
    EXPECT_TRUE(report.blocks[1].ok);  // (a, b) is right
    failed += !report.ok && !report.blocks[0].ok;
  }
  EXPECT_EQ(failed, static_cast<int>(states.size()));
}

}  // namespace
}  // namespace dvio
