// RelativePoseFactor (PAPER.md eq. 14-15 corrected): Jacobians against central differences
// at random points with large residuals, zero residual at the truth, the camera extrinsic
// really used, and non-positive-definite information rejected or regularized.
#include "dvio/factors/relative_pose_factor.h"

#include <gtest/gtest.h>

#include "tests/support/factor_checks.h"

namespace dvio {
namespace {

using testing::ExpectJacobiansOk;

SE3 EurocLikeTbc() {
  // Roughly EuRoC cam0 in body: camera looks along body x, offset a few cm.
  Eigen::Matrix3d R;
  R << 0.0149, -0.9999, 0.0041, 0.9997, 0.0150, 0.0257, -0.0258, 0.0038, 0.9997;
  return SE3(SO3::FromMatrix(R), Eigen::Vector3d(-0.0216, -0.0647, 0.0098));
}

Matrix6d SomeInformation() {
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Random();
  return A * A.transpose() + Matrix6d::Identity();
}

TEST(RelativePoseFactorTest, JacobiansAtLargeResiduals) {
  const SE3 T_w_ref(SO3::Exp(Eigen::Vector3d(0.3, -0.2, 1.1)), Eigen::Vector3d(1, 2, 0.5));
  const SE3 T_w_cur(SO3::Exp(Eigen::Vector3d(-0.4, 0.6, 0.2)), Eigen::Vector3d(-0.5, 1.5, 1.2));
  const SE3 T_b_c = EurocLikeTbc();
  const SE3 T_hat = (T_w_ref * T_b_c).inverse() * (T_w_cur * T_b_c);
  RelativePoseFactor f(X(0), X(1), T_hat, SomeInformation(), T_b_c);
  Values v;
  v.Insert(X(0), T_w_ref);
  v.Insert(X(1), T_w_cur);
  EXPECT_LT(f.UnwhitenedResidual(v).norm(), 1e-12);
  for (double sigma : {0.1, 0.5, 1.5}) ExpectJacobiansOk(f, v, 5, sigma);
  // Identity extrinsic and a measurement far from the truth.
  RelativePoseFactor g(X(0), X(1), SE3(SO3::Exp(Eigen::Vector3d(1, 0, 0)), Eigen::Vector3d(3, 0, 0)),
                       Matrix6d::Identity(), SE3());
  ExpectJacobiansOk(g, v, 5, 0.5);
}

TEST(RelativePoseFactorTest, ExtrinsicMatters) {
  const SE3 T_w_ref;
  const SE3 T_w_cur(SO3::Exp(Eigen::Vector3d(0, 0, 0.5)), Eigen::Vector3d(1, 0, 0));
  const SE3 T_b_c = EurocLikeTbc();
  const SE3 T_hat_body = T_w_ref.inverse() * T_w_cur;  // wrong: body relative pose
  RelativePoseFactor f(X(0), X(1), T_hat_body, Matrix6d::Identity(), T_b_c);
  Values v;
  v.Insert(X(0), T_w_ref);
  v.Insert(X(1), T_w_cur);
  EXPECT_GT(f.UnwhitenedResidual(v).norm(), 1e-3);
  // The residual's translation part is the relative translation R_ref^T (p_c - p_ref) of the
  // cameras (PAPER.md erratum of eq. 14), here with T_b_c = identity.
  RelativePoseFactor g(X(0), X(1), SE3(), Matrix6d::Identity(), SE3());
  const Eigen::VectorXd r = g.UnwhitenedResidual(v);
  EXPECT_NEAR(r(3), 1.0, 1e-12);
  EXPECT_NEAR(r(2), 0.5, 1e-12);
}

TEST(RelativePoseFactorTest, InformationScaleAndRejection) {
  const Matrix6d H = SomeInformation();
  RelativePoseOptions options;
  options.information_scale = 0.25;
  auto f = RelativePoseFactor::FromTracker(X(0), X(1), SE3(), H, SE3(), options);
  EXPECT_LT((f->noise_model().information() - 0.25 * H).norm(), 1e-9 * H.norm());

  Matrix6d bad = Matrix6d::Identity();
  bad(2, 2) = -1.0;
  EXPECT_THROW(RelativePoseFactor(X(0), X(1), SE3(), bad, SE3()), std::invalid_argument);
  Matrix6d zero = Matrix6d::Zero();
  EXPECT_THROW(RelativePoseFactor(X(0), X(1), SE3(), zero, SE3()), std::invalid_argument);
  Matrix6d nan = Matrix6d::Identity();
  nan(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RelativePoseFactor(X(0), X(1), SE3(), nan, SE3()), std::invalid_argument);
  EXPECT_THROW(RelativePoseFactor(X(0), X(0), SE3(), H, SE3()), std::invalid_argument);

  Matrix6d fixed;
  int raised = 0;
  ASSERT_TRUE(RegularizeInformation(bad, 1e-6, &fixed, &raised));
  EXPECT_EQ(raised, 1);
  EXPECT_NO_THROW(RelativePoseFactor(X(0), X(1), SE3(), fixed, SE3()));
  EXPECT_NEAR(fixed(2, 2), 1e-6, 1e-12);
  EXPECT_FALSE(RegularizeInformation(nan, 1e-6, &fixed));
}

}  // namespace
}  // namespace dvio
