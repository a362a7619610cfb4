// Prior and between factors on every supported type pass the Jacobian checker at random
// points with large residuals (tangent perturbations of 0.5 and 1.5).
#include <gtest/gtest.h>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "tests/support/factor_checks.h"

namespace dvio {
namespace {

using testing::ExpectJacobiansOk;

template <typename T>
Values TwoValues(const T& a, const T& b) {
  Values v;
  v.Insert(X(0), a);
  v.Insert(X(1), b);
  return v;
}

TEST(PoseFactorsTest, PriorSE3) {
  const SE3 prior(SO3::Exp(Eigen::Vector3d(0.5, -0.3, 1.0)), Eigen::Vector3d(1, -2, 3));
  PriorFactor<SE3> f(X(0), prior, NoiseModel::Isotropic(6, 0.1));
  Values v;
  v.Insert(X(0), prior);
  for (double sigma : {0.5, 1.5}) ExpectJacobiansOk(f, v, 5, sigma);
  EXPECT_LT(f.UnwhitenedResidual(v).norm(), 1e-12);
}

TEST(PoseFactorsTest, BetweenSE3) {
  const SE3 a(SO3::Exp(Eigen::Vector3d(0.5, -0.3, 1.0)), Eigen::Vector3d(1, -2, 3));
  const SE3 b(SO3::Exp(Eigen::Vector3d(-0.2, 0.8, 0.1)), Eigen::Vector3d(-1, 0.5, 2));
  BetweenFactor<SE3> f(X(0), X(1), a.inverse() * b, NoiseModel::Isotropic(6, 0.1));
  for (double sigma : {0.5, 1.5}) ExpectJacobiansOk(f, TwoValues(a, b), 5, sigma);
  EXPECT_LT(f.UnwhitenedResidual(TwoValues(a, b)).norm(), 1e-12);
}

TEST(PoseFactorsTest, PriorAndBetweenSE2) {
  const SE2 a(0.7, Eigen::Vector2d(1, 2)), b(-2.5, Eigen::Vector2d(-1, 0.3));
  PriorFactor<SE2> p(X(0), a, NoiseModel::Isotropic(3, 0.1));
  BetweenFactor<SE2> f(X(0), X(1), a.inverse() * b, NoiseModel::Isotropic(3, 0.1));
  for (double sigma : {0.5, 1.5}) {
    ExpectJacobiansOk(p, TwoValues(a, b), 5, sigma);
    ExpectJacobiansOk(f, TwoValues(a, b), 5, sigma);
  }
  EXPECT_LT(f.UnwhitenedResidual(TwoValues(a, b)).norm(), 1e-12);
}

TEST(PoseFactorsTest, VectorsAndBiases) {
  BetweenFactor<Eigen::Vector3d> fv(X(0), X(1), Eigen::Vector3d(1, 2, 3), NoiseModel::Unit(3));
  ExpectJacobiansOk(fv, TwoValues(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)));
  BetweenFactor<ImuBias> fb(X(0), X(1), ImuBias(), NoiseModel::Unit(6));
  ExpectJacobiansOk(fb, TwoValues(ImuBias(), ImuBias()));
  PriorFactor<VectorN<4>> fn(X(0), Eigen::Vector4d(1, 2, 3, 4), NoiseModel::Unit(4));
  Values v;
  v.Insert(X(0), Eigen::VectorXd(Eigen::Vector4d(0, 1, 0, 1)));
  ExpectJacobiansOk(fn, v);
  Values wrong;
  wrong.Insert(X(0), Eigen::VectorXd(Eigen::Vector3d(0, 1, 0)));
  EXPECT_THROW(fn.Error(wrong), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
