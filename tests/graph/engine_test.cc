// Keys, values, noise models, robust kernels and the Factor base (whitening, IRLS
// reweighting, type errors) and first-estimate Jacobians (FirstEstimateFactor).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/graph/first_estimate_factor.h"
#include "dvio/graph/jacobian_checker.h"

namespace dvio {
namespace {

TEST(KeyTest, PrintsLetterAndIndex) {
  EXPECT_EQ(X(12).ToString(), "x12");
  EXPECT_EQ(Key('B', 3).ToString(), "b3");
  EXPECT_LT(X(1), X(2));
  EXPECT_NE(X(1), V(1));
  EXPECT_THROW(Key('1', 0), std::invalid_argument);
}

TEST(ValuesTest, TypedAccessAndErrors) {
  Values values;
  values.Insert(X(0), SE3());
  values.Insert(V(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(values.Insert(X(0), SE3()), std::invalid_argument);
  EXPECT_EQ(values.at<Eigen::Vector3d>(V(0)).y(), 2.0);
  EXPECT_THROW(values.at<SE3>(V(0)), std::invalid_argument);
  EXPECT_THROW(values.at<SE3>(X(5)), std::out_of_range);
  EXPECT_THROW(values.Update(X(0), Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_EQ(values.Dim(X(0)), 6);
  const double delta[3] = {1, 1, 1};
  values.RetractInPlace(V(0), delta);
  EXPECT_EQ(values.at<Eigen::Vector3d>(V(0)).z(), 4.0);
}

TEST(NoiseModelTest, WhiteningMatchesInformation) {
  Eigen::Matrix3d A;
  A << 2, 0.3, 0.1, 0.3, 1, -0.2, 0.1, -0.2, 0.5;
  const NoiseModel full = NoiseModel::FromCovariance(A);
  Eigen::Vector3d r(0.3, -0.4, 1.0);
  Eigen::Vector3d e = r;
  full.WhitenInPlace(e.data());
  EXPECT_NEAR(e.squaredNorm(), r.dot(A.inverse() * r), 1e-12);
  const NoiseModel diag = NoiseModel::Diagonal(Eigen::Vector3d(0.1, 2, 4));
  e = r;
  diag.WhitenInPlace(e.data());
  EXPECT_NEAR(e(0), 3.0, 1e-12);
  EXPECT_NEAR(e(2), 0.25, 1e-12);
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(2, 2) = -1;
  EXPECT_THROW(NoiseModel::FromInformation(bad), std::invalid_argument);
  EXPECT_THROW(NoiseModel::Isotropic(3, 0.0), std::invalid_argument);
}

// rho' and rho'' of every kernel against central differences of rho, inside and outside
// the threshold.
TEST(RobustKernelTest, DerivativesMatchNumeric) {
  for (const char* name : {"huber", "cauchy", "tukey"}) {
    const auto kernel = MakeRobustKernel(name, 1.5);
    for (double s : {0.01, 0.5, 2.0, 2.4, 3.0, 10.0, 100.0}) {
      const double h = 1e-6 * std::max(1.0, s);
      const RobustValue v = kernel->Evaluate(s);
      const RobustValue vp = kernel->Evaluate(s + h), vm = kernel->Evaluate(s - h);
      EXPECT_NEAR(v.drho, (vp.rho - vm.rho) / (2 * h), 1e-6) << name << " s=" << s;
      EXPECT_NEAR(v.d2rho, (vp.drho - vm.drho) / (2 * h), 1e-5) << name << " s=" << s;
    }
  }
  // Huber: the paper's eq. 18 weight (corrected): 1 inside, k/|x| outside.
  const HuberKernel huber(2.0);
  EXPECT_DOUBLE_EQ(huber.Evaluate(3.9).drho, 1.0);
  EXPECT_DOUBLE_EQ(huber.Evaluate(16.0).drho, 0.5);
  EXPECT_THROW(MakeRobustKernel("l3", 1.0), std::invalid_argument);
}

// Linearize's output must be the Gauss-Newton model of the robust cost: the gradient
// J_w^T e_w equals the numerical gradient of the cost 0.5 rho(|S r|^2).
TEST(FactorTest, LinearizeGivesGradientOfRobustCost) {
  const SE3 measured(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 0, 0));
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  cov(0, 1) = cov(1, 0) = 0.004;
  const BetweenFactor<SE3> f(X(0), X(1), measured, NoiseModel::FromCovariance(cov),
                             MakeRobustKernel("huber", 1.0));
  Values values;
  values.Insert(X(0), SE3(SO3::Exp(Eigen::Vector3d(0.3, 0.1, 0)), Eigen::Vector3d(0.2, 0.1, 0)));
  values.Insert(X(1), SE3(SO3::Exp(Eigen::Vector3d(0, 0.5, 0.2)), Eigen::Vector3d(1.5, 0.3, -0.2)));
  Eigen::Matrix<double, 6, 1> e;
  Eigen::Matrix<double, 6, 6> J0, J1;
  double* jac[2] = {J0.data(), J1.data()};
  const double cost = f.Linearize(values, e.data(), jac);
  EXPECT_NEAR(cost, f.Error(values), 1e-12);
  EXPECT_GT(f.WhitenedResidual(values).norm(), 1.0);  // outside the Huber threshold
  const Eigen::Matrix<double, 6, 1> grad = J1.transpose() * e;
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d(k) = h;
    Values plus = values, minus = values;
    plus.RetractInPlace(X(1), d.data());
    d(k) = -h;
    minus.RetractInPlace(X(1), d.data());
    EXPECT_NEAR(grad(k), (f.Error(plus) - f.Error(minus)) / (2 * h), 1e-5) << k;
  }
}

TEST(FirstEstimateFactorTest, JacobiansAtTheFirstEstimateResidualAtTheCurrentValue) {
  auto f = std::make_shared<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Unit(6));
  Values first;
  first.Insert(X(0), SE3(SO3::Exp(Eigen::Vector3d(0.4, 0, 0)), Eigen::Vector3d::Zero()));
  Values now;
  now.Insert(X(0), SE3(SO3::Exp(Eigen::Vector3d(0, 0.9, 0)), Eigen::Vector3d(1, 0, 0)));
  const FirstEstimateFactor fej(f, first);
  EXPECT_TRUE(fej.all_keys_fixed());
  Eigen::Matrix<double, 6, 1> r_fej, r_first, r_now;
  Eigen::Matrix<double, 6, 6> J_fej, J_first, J_now;
  double* jac_fej[1] = {J_fej.data()};
  double* jac_first[1] = {J_first.data()};
  double* jac_now[1] = {J_now.data()};
  fej.Linearize(now, r_fej.data(), jac_fej);
  f->Linearize(first, r_first.data(), jac_first);
  f->Linearize(now, r_now.data(), jac_now);  // the wrapped factor itself is unchanged
  EXPECT_LT((J_fej - J_first).norm(), 1e-15);
  EXPECT_GT((J_now - J_first).norm(), 0.1);  // the two points differ enough to tell
  EXPECT_LT((r_fej - f->WhitenedResidual(now)).norm(), 1e-15);
  EXPECT_LT((r_now - r_fej).norm(), 1e-15);
  EXPECT_EQ(fej.Error(now), f->Error(now));
}

TEST(FirstEstimateFactorTest, KeysWithoutAFirstEstimateUseTheCurrentValue) {
  // A between factor with a first estimate for x0 only: d r / d x0 and d r / d x1 are the
  // wrapped factor's at the mixed point (x0 first, x1 current), and the Huber weight comes
  // from the residual at the current values (the kernel is the wrapped factor's, shared).
  const auto huber = MakeRobustKernel("huber", 0.5);
  auto f = std::make_shared<BetweenFactor<SE3>>(
      X(0), X(1), SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 2, 3)),
      NoiseModel::Isotropic(6, 0.1), huber);
  const SE3 x0_first(SO3::Exp(Eigen::Vector3d(0.3, 0.1, 0)), Eigen::Vector3d(0, 1, 0));
  const SE3 x0_now(SO3::Exp(Eigen::Vector3d(-0.5, 0.2, 0.7)), Eigen::Vector3d(2, 0, 1));
  const SE3 x1_now(SO3::Exp(Eigen::Vector3d(0.2, 0.4, -0.1)), Eigen::Vector3d(1, 3, 2));
  Values first, now, mixed;
  first.Insert(X(0), x0_first);
  first.Insert(X(7), x1_now);  // a key of another factor: ignored
  now.Insert(X(0), x0_now);
  now.Insert(X(1), x1_now);
  mixed.Insert(X(0), x0_first);
  mixed.Insert(X(1), x1_now);
  const FirstEstimateFactor fej(f, first);
  EXPECT_FALSE(fej.all_keys_fixed());
  EXPECT_EQ(fej.first_estimates().size(), 1u);
  EXPECT_EQ(fej.shared_robust_kernel(), huber);
  EXPECT_EQ(fej.Name(), "FirstEstimate<" + f->Name() + ">");
  Eigen::Matrix<double, 6, 1> r_fej, r_mixed;
  Eigen::Matrix<double, 6, 6> J0_fej, J1_fej, J0_mixed, J1_mixed;
  double* jac_fej[2] = {J0_fej.data(), J1_fej.data()};
  double* jac_mixed[2] = {J0_mixed.data(), J1_mixed.data()};
  fej.EvaluateUnwhitened(now, r_fej.data(), jac_fej);
  f->EvaluateUnwhitened(mixed, r_mixed.data(), jac_mixed);
  EXPECT_LT((J0_fej - J0_mixed).norm(), 1e-15);
  EXPECT_LT((J1_fej - J1_mixed).norm(), 1e-15);
  EXPECT_LT((r_fej - f->UnwhitenedResidual(now)).norm(), 1e-15);
  // Whitened and reweighted: the weight of the current residual (Huber active here).
  const double s = f->WhitenedResidual(now).squaredNorm();
  ASSERT_GT(s, 0.25);
  const double w = std::sqrt(huber->Evaluate(s).drho);
  Eigen::Matrix<double, 6, 1> e;
  Eigen::Matrix<double, 6, 6> K0, K1;
  double* jac_lin[2] = {K0.data(), K1.data()};
  fej.Linearize(now, e.data(), jac_lin);
  EXPECT_LT((e - w * f->WhitenedResidual(now)).norm(), 1e-12);
  EXPECT_LT((K0 - w * 10.0 * J0_mixed).norm(), 1e-10);
}

TEST(FirstEstimateFactorTest, RefusesWhatCannotBeWrapped) {
  auto f = std::make_shared<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Unit(6));
  Values other;
  other.Insert(X(3), SE3());
  EXPECT_THROW(FirstEstimateFactor(f, other), std::invalid_argument);
  EXPECT_THROW(FirstEstimateFactor(nullptr, other), std::invalid_argument);
  // WithFirstEstimates: a factor without a first-estimate key is returned as it is.
  EXPECT_EQ(WithFirstEstimates(f, other), f);
  Values x0;
  x0.Insert(X(0), SE3());
  EXPECT_NE(WithFirstEstimates(f, x0), f);
}

TEST(FactorTest, WrongVariableTypeIsNamed) {
  const PriorFactor<SE3> f(X(3), SE3(), NoiseModel::Unit(6));
  Values values;
  values.Insert(X(3), Eigen::Vector3d::Zero());
  try {
    f.Error(values);
    FAIL() << "expected a type error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x3"), std::string::npos) << e.what();
  }
  FactorGraph graph;
  graph.Emplace<PriorFactor<SE3>>(X(4), SE3(), NoiseModel::Unit(6));
  EXPECT_THROW(graph.CheckValuesCover(values), std::invalid_argument);
}

// The checker itself must be able to fail: a factor with a deliberately wrong Jacobian.
class WrongJacobianFactor final : public SizedFactor<3, Eigen::Vector3d> {
 public:
  WrongJacobianFactor() : SizedFactor({V(0)}, NoiseModel::Unit(3)) {}
  Residual Evaluate(const Eigen::Vector3d& v, Jacobian<Eigen::Vector3d>* J) const override {
    if (J) *J = 2.0 * Eigen::Matrix3d::Identity();  // true Jacobian: diag(2 v)
    return v.cwiseProduct(v);
  }
  std::string Name() const override { return "WrongJacobianFactor"; }
};

TEST(JacobianCheckerTest, NamesTheWrongBlock) {
  Values values;
  values.Insert(V(0), Eigen::Vector3d(0.3, 2.0, -1.0));
  const JacobianCheckReport report = CheckJacobians(WrongJacobianFactor(), values);
  EXPECT_FALSE(report.ok);
  ASSERT_EQ(report.blocks.size(), 1u);
  EXPECT_EQ(report.blocks[0].key, V(0));
  EXPECT_NE(report.ToString().find("d_res_d_v0"), std::string::npos);
}

}  // namespace
}  // namespace dvio
