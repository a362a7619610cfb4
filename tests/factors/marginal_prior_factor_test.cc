// MarginalPriorFactor (PAPER.md eq. 19): Jacobian checker on mixed-type variables at large
// perturbations, the stored quadratic reproduces H and b, first-estimate Jacobians are used
// by Linearize, rank-deficient H keeps its range, indefinite H is rejected.
#include "dvio/factors/marginal_prior_factor.h"

#include <gtest/gtest.h>

#include "tests/support/factor_checks.h"

namespace dvio {
namespace {

using testing::ExpectJacobiansOk;

Values MixedPoint() {
  Values x0;
  x0.Insert(X(0), SE3(SO3::Exp(Eigen::Vector3d(0.2, 0.4, -0.9)), Eigen::Vector3d(1, 2, 3)));
  x0.Insert(V(0), Eigen::Vector3d(0.5, -0.1, 0.2));
  x0.Insert(B(0), ImuBias(Eigen::Vector3d(0.01, 0.02, -0.01), Eigen::Vector3d(0.1, 0, -0.2)));
  x0.Insert(X(1), SE2(0.4, Eigen::Vector2d(1, -1)));
  return x0;
}

std::vector<Key> MixedKeys() { return {X(0), V(0), B(0), X(1)}; }

Eigen::MatrixXd RandomSpd(int n, int rank, unsigned seed) {
  std::srand(seed);
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(rank, n);
  return A.transpose() * A;
}

TEST(MarginalPriorFactorTest, JacobiansAndQuadratic) {
  const Values x0 = MixedPoint();
  const int n = 6 + 3 + 6 + 3;
  const Eigen::MatrixXd H = RandomSpd(n, n, 3) + Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
  auto f = MarginalPriorFactor::FromHessian(MixedKeys(), x0, H, b);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->rank(), n);
  EXPECT_LT((f->Hessian() - H).norm(), 1e-10 * H.norm());
  EXPECT_LT((f->Gradient() - b).norm(), 1e-10);
  EXPECT_LT(f->dropped_gradient_norm(), 1e-10);
  for (double sigma : {0.1, 0.5, 1.2}) ExpectJacobiansOk(*f, x0, 5, sigma);

  // E(x) - E(x0) = b^T dx + 0.5 dx^T H dx exactly for vector-space moves.
  Values x = x0;
  Eigen::VectorXd dv(3);
  dv << 0.3, -0.2, 0.1;
  x.Update(V(0), Eigen::Vector3d(x0.at<Eigen::Vector3d>(V(0)) + dv));
  Eigen::VectorXd dx = Eigen::VectorXd::Zero(n);
  dx.segment<3>(6) = dv;
  EXPECT_NEAR(f->Error(x) - f->Error(x0), b.dot(dx) + 0.5 * dx.dot(H * dx), 1e-9);
}

TEST(MarginalPriorFactorTest, FirstEstimateJacobians) {
  const Values x0 = MixedPoint();
  const int n = 18;
  auto f = MarginalPriorFactor::FromHessian(MixedKeys(), x0, RandomSpd(n, n, 5),
                                            Eigen::VectorXd::Random(n));
  ASSERT_TRUE(f->has_fixed_linearization_point());
  const Values x = RandomlyPerturbed(x0, 0.7, 42);
  std::vector<Eigen::MatrixXd> J(4);
  std::vector<double*> ptr(4);
  for (int i = 0; i < 4; ++i) {
    J[i].resize(f->rank(), f->variable_dim(i));
    ptr[i] = J[i].data();
  }
  Eigen::VectorXd r(f->rank());
  f->Linearize(x, r.data(), ptr.data());
  // Linearize: residual at x, Jacobian = the constant S blocks (first estimate).
  EXPECT_LT((r - f->UnwhitenedResidual(x)).norm(), 1e-12);
  EXPECT_LT((J[0] - f->sqrt_information().leftCols(6)).norm(), 1e-12);
  // ... while the exact Jacobian at x differs (rotation moved).
  const JacobianCheckReport report = CheckJacobians(*f, x);
  EXPECT_TRUE(report.ok) << report.ToString();
  EXPECT_GT((report.blocks[0].analytic - J[0]).norm(), 1e-3);
}

TEST(MarginalPriorFactorTest, RankDeficientAndBadInput) {
  const Values x0 = MixedPoint();
  const int n = 18;
  const Eigen::MatrixXd H = RandomSpd(n, 11, 7);  // rank 11
  const Eigen::VectorXd b = H * Eigen::VectorXd::Random(n);  // in the range of H
  auto f = MarginalPriorFactor::FromHessian(MixedKeys(), x0, H, b, 1e-10);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->rank(), 11);
  EXPECT_LT((f->Hessian() - H).norm(), 1e-9 * H.norm());
  EXPECT_LT(f->dropped_gradient_norm(), 1e-9 * b.norm());
  ExpectJacobiansOk(*f, x0, 3, 0.5);

  EXPECT_EQ(MarginalPriorFactor::FromHessian(MixedKeys(), x0, Eigen::MatrixXd::Zero(n, n),
                                             Eigen::VectorXd::Zero(n)),
            nullptr);
  Eigen::MatrixXd indefinite = Eigen::MatrixXd::Identity(n, n);
  indefinite(3, 3) = -1;
  EXPECT_THROW(MarginalPriorFactor::FromHessian(MixedKeys(), x0, indefinite,
                                                Eigen::VectorXd::Zero(n)),
               std::invalid_argument);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Identity(n, n);
  nan(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(MarginalPriorFactor::FromHessian(MixedKeys(), x0, nan, Eigen::VectorXd::Zero(n)),
               std::invalid_argument);
  EXPECT_THROW(MarginalPriorFactor::FromHessian(MixedKeys(), x0, Eigen::MatrixXd::Identity(5, 5),
                                                Eigen::VectorXd::Zero(5)),
               std::invalid_argument);
  // Evaluating on a value of another type names the key.
  Values wrong = x0;
  wrong.InsertOrAssign(V(0), Eigen::VectorXd(Eigen::VectorXd::Zero(3)));
  EXPECT_THROW(f->Error(wrong), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
