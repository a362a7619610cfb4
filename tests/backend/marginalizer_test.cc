// Marginalizer (PAPER.md eq. 19): on a linear-Gaussian problem, marginalize-then-solve
// equals solving the full problem (estimate and covariance of the kept variables to 1e-9),
// also when marginalizing twice in a row (a prior feeding the next prior); on a nonlinear
// VIO-like graph, the Gauss-Newton step of the reduced problem equals the full step.
#include "dvio/solvers/marginalizer.h"

#include <gtest/gtest.h>

#include <random>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/factors/relative_pose_factor.h"

namespace dvio {
namespace {

// r = A x_i + B x_j - z: a generic linear factor.
class LinearFactor final : public SizedFactor<3, Eigen::Vector3d, Eigen::Vector3d> {
 public:
  LinearFactor(Key i, Key j, const Eigen::Matrix3d& A, const Eigen::Matrix3d& B,
               const Eigen::Vector3d& z, double sigma)
      : SizedFactor({i, j}, NoiseModel::Isotropic(3, sigma)), A_(A), B_(B), z_(z) {}
  Residual Evaluate(const Eigen::Vector3d& x_i, const Eigen::Vector3d& x_j,
                    Jacobian<Eigen::Vector3d>* d_i, Jacobian<Eigen::Vector3d>* d_j) const override {
    if (d_i) *d_i = A_;
    if (d_j) *d_j = B_;
    return A_ * x_i + B_ * x_j - z_;
  }
  std::string Name() const override { return "LinearFactor"; }

 private:
  Eigen::Matrix3d A_, B_;
  Eigen::Vector3d z_;
};

struct Solution {
  Eigen::VectorXd x;    // stacked over `keys`
  Eigen::MatrixXd cov;  // H^-1 over `keys`
};

// Solves the (linear) problem exactly: x = x0 - H^-1 b over the given ordering, and returns
// the rows of `wanted`.
Solution SolveLinear(const FactorGraph& graph, const Values& values, const std::vector<Key>& all,
                     const std::vector<Key>& wanted) {
  const DenseLinearSystem sys = LinearizeDense(graph.factors(), values, all);
  const Eigen::MatrixXd cov = sys.H.inverse();
  const Eigen::VectorXd dx = -cov * sys.b;
  Solution s;
  s.x.resize(3 * wanted.size());
  s.cov.resize(3 * wanted.size(), 3 * wanted.size());
  for (size_t a = 0; a < wanted.size(); ++a) {
    const int oa = sys.OffsetOf(wanted[a]);
    s.x.segment<3>(3 * a) = values.at<Eigen::Vector3d>(wanted[a]) + dx.segment<3>(oa);
    for (size_t c = 0; c < wanted.size(); ++c) {
      s.cov.block<3, 3>(3 * a, 3 * c) = cov.block<3, 3>(oa, sys.OffsetOf(wanted[c]));
    }
  }
  return s;
}

FactorGraph RandomLinearGraph(int num, Values* values) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  auto mat = [&] {
    Eigen::Matrix3d M;
    for (int i = 0; i < 9; ++i) M(i) = n01(rng);
    return M;
  };
  auto vec = [&] { return Eigen::Vector3d(n01(rng), n01(rng), n01(rng)); };
  FactorGraph g;
  g.Emplace<PriorFactor<Eigen::Vector3d>>(X(0), vec(), NoiseModel::Isotropic(3, 0.5));
  for (int i = 0; i + 1 < num; ++i) {
    g.Emplace<LinearFactor>(X(i), X(i + 1), mat(), mat(), vec(), 0.3);
    if (i + 3 < num) g.Emplace<LinearFactor>(X(i), X(i + 3), mat(), mat(), vec(), 1.1);
  }
  for (int i = 0; i < num; ++i) values->Insert(X(i), vec());  // NOT the solution
  return g;
}

TEST(MarginalizerTest, LinearGaussianMarginalizeThenSolveEqualsFullSolve) {
  Values values;
  const FactorGraph full = RandomLinearGraph(8, &values);
  const std::vector<Key> all = full.Keys();
  const std::vector<Key> kept = {X(2), X(4), X(5), X(6), X(7)};
  const Solution reference = SolveLinear(full, values, all, kept);

  const MarginalizationResult res = Marginalize(full, values, {X(0), X(1), X(3)});
  ASSERT_NE(res.prior, nullptr);
  EXPECT_EQ(res.eliminated_rank, 9);
  EXPECT_EQ(res.neighbour_keys, (std::vector<Key>{X(2), X(4), X(6)}));
  const Solution reduced = SolveLinear(res.remaining, values, kept, kept);
  EXPECT_LT((reduced.x - reference.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((reduced.cov - reference.cov).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(reference.cov.norm(), 1e-3);  // a meaningful comparison

  // Marginalize again (the prior itself is marginalized into the next one).
  const MarginalizationResult res2 = Marginalize(res.remaining, values, {X(2), X(4)});
  const std::vector<Key> kept2 = {X(5), X(6), X(7)};
  const Solution reference2 = SolveLinear(full, values, all, kept2);
  const Solution reduced2 = SolveLinear(res2.remaining, values, kept2, kept2);
  EXPECT_LT((reduced2.x - reference2.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((reduced2.cov - reference2.cov).cwiseAbs().maxCoeff(), 1e-9);

  // Solving after the kept values moved (the prior is linear in dx) gives the same answer.
  Values moved = values;
  for (Key k : kept2)
    moved.Update(k,
                 Eigen::Vector3d(values.at<Eigen::Vector3d>(k) + Eigen::Vector3d(0.3, -1.0, 2.0)));
  const Solution reduced3 = SolveLinear(res2.remaining, moved, kept2, kept2);
  EXPECT_LT((reduced3.x - reference2.x).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(MarginalizerTest, WeakDirectionsSurviveNextToStrongFactors) {
  // The dynamic range of a VIO window: IMU-like factors with information ~1e10 next to a
  // bias-like prior with information ~0.1. The marginal prior must keep the weak
  // direction (a rounding floor of 1e-10 max|H| once dropped it: the issue 6 regression,
  // window ATE on V1_01 0.080 m -> 0.169 m).
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01;
  auto mat = [&] {
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 9; ++i) M(i) += 0.3 * n01(rng);
    return M;
  };
  auto vec = [&] { return Eigen::Vector3d(n01(rng), n01(rng), n01(rng)); };
  Values values;
  for (int i = 0; i < 4; ++i) values.Insert(X(i), vec());
  FactorGraph g;
  g.Emplace<PriorFactor<Eigen::Vector3d>>(X(0), vec(), NoiseModel::Isotropic(3, 3.0));
  g.Emplace<LinearFactor>(X(0), X(1), mat(), -mat(), vec(), 1e-5);
  g.Emplace<LinearFactor>(X(1), X(2), mat(), -mat(), vec(), 1e-5);
  g.Emplace<LinearFactor>(X(2), X(3), mat(), -mat(), vec(), 1e-2);
  const std::vector<Key> all = g.Keys();
  const std::vector<Key> kept = {X(2), X(3)};
  const Solution reference = SolveLinear(g, values, all, kept);
  const MarginalizationResult res = Marginalize(g, values, {X(0), X(1)});
  ASSERT_NE(res.prior, nullptr);
  EXPECT_EQ(res.prior->rank(), 3);
  const Solution reduced = SolveLinear(res.remaining, values, kept, kept);
  // The weak direction's variance is ~9: H's condition number (~1e11) limits the
  // agreement of the two dense inverses to ~1e-5 relative.
  EXPECT_GT(reference.cov.norm(), 1.0);
  EXPECT_LT((reduced.cov - reference.cov).norm(), 1e-4 * reference.cov.norm());
  EXPECT_LT((reduced.x - reference.x).norm(), 1e-4 * std::max(1.0, reference.x.norm()));
}

TEST(MarginalizerTest, NonlinearGaussNewtonStepMatchesFullStep) {
  // Three body states with poses, velocities and biases, prior on the first, relative-pose
  // and between factors; marginalize state 0.
  Values values;
  FactorGraph g;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  auto vec = [&](double s) { return Eigen::Vector3d(s * n01(rng), s * n01(rng), s * n01(rng)); };
  for (int i = 0; i < 3; ++i) {
    values.Insert(X(i), SE3(SO3::Exp(vec(0.5)), vec(1.0)));
    values.Insert(V(i), vec(1.0));
    values.Insert(B(i), ImuBias(vec(0.01), vec(0.1)));
  }
  g.Emplace<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Isotropic(6, 0.1));
  g.Emplace<PriorFactor<Eigen::Vector3d>>(V(0), Eigen::Vector3d::Zero(),
                                          NoiseModel::Isotropic(3, 1));
  g.Emplace<PriorFactor<ImuBias>>(B(0), ImuBias(), NoiseModel::Isotropic(6, 0.1));
  const SE3 T_b_c(SO3::Exp(Eigen::Vector3d(1.5, 0, 0.1)), Eigen::Vector3d(0.05, 0.01, 0));
  for (int i = 0; i < 2; ++i) {
    g.Emplace<RelativePoseFactor>(X(0), X(i + 1), SE3(SO3::Exp(vec(0.3)), vec(1)),
                                  Matrix6d::Identity() * 100, T_b_c);
    g.Emplace<BetweenFactor<Eigen::Vector3d>>(V(i), V(i + 1), vec(0.1),
                                              NoiseModel::Isotropic(3, 0.2));
    g.Emplace<BetweenFactor<ImuBias>>(B(i), B(i + 1), ImuBias(), NoiseModel::Isotropic(6, 0.01));
  }
  g.Emplace<BetweenFactor<SE3>>(X(1), X(2), SE3(), NoiseModel::Isotropic(6, 0.3));
  const std::vector<Key> all = g.Keys();
  const DenseLinearSystem full = LinearizeDense(g.factors(), values, all);
  const Eigen::VectorXd dx_full = -full.H.ldlt().solve(full.b);

  const MarginalizationResult res = Marginalize(g, values, {X(0), V(0), B(0)});
  ASSERT_NE(res.prior, nullptr);
  EXPECT_EQ(res.eliminated_rank, 15);
  std::vector<Key> kept;
  for (Key k : all) {
    if (k.index() != 0) kept.push_back(k);
  }
  const DenseLinearSystem reduced = LinearizeDense(res.remaining.factors(), values, kept);
  const Eigen::VectorXd dx_red = -reduced.H.ldlt().solve(reduced.b);
  for (Key k : kept) {
    const int d = values.Dim(k);
    const Eigen::VectorXd a = dx_full.segment(full.OffsetOf(k), d);
    const Eigen::VectorXd c = dx_red.segment(reduced.OffsetOf(k), d);
    EXPECT_LT((a - c).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, a.norm())) << k;
  }
  // Marginal covariance of the kept block equals the block of the full inverse.
  const Eigen::MatrixXd cov_full = full.H.inverse();
  const Eigen::MatrixXd cov_red = reduced.H.inverse();
  const int o = full.OffsetOf(X(2)), r = reduced.OffsetOf(X(2));
  EXPECT_LT((cov_full.block(o, o, 6, 6) - cov_red.block(r, r, 6, 6)).cwiseAbs().maxCoeff(),
            1e-9 * cov_full.block(o, o, 6, 6).norm());
}

TEST(MarginalizerTest, PriorAtAGivenLinearizationPointHasTheSameGradient) {
  // First-estimate use: the prior is expressed about x0 (given for some keys), its
  // Hessian unchanged and its gradient at the current values still the Schur gradient.
  Values values;
  FactorGraph g;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  auto vec = [&](double s) { return Eigen::Vector3d(s * n01(rng), s * n01(rng), s * n01(rng)); };
  for (int i = 0; i < 3; ++i) values.Insert(X(i), SE3(SO3::Exp(vec(0.5)), vec(1.0)));
  g.Emplace<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Isotropic(6, 0.1));
  g.Emplace<BetweenFactor<SE3>>(X(0), X(1), SE3(SO3::Exp(vec(0.2)), vec(1)),
                                NoiseModel::Isotropic(6, 0.2));
  g.Emplace<BetweenFactor<SE3>>(X(0), X(2), SE3(SO3::Exp(vec(0.2)), vec(1)),
                                NoiseModel::Isotropic(6, 0.3));
  Values lin;
  const SE3 x1_0 = values.at<SE3>(X(1)).Retract(
      (Eigen::Matrix<double, 6, 1>() << vec(0.05), vec(0.1)).finished());
  lin.Insert(X(1), x1_0);
  const MarginalizationResult plain = Marginalize(g, values, {X(0)});
  const MarginalizationResult fej = Marginalize(g, values, {X(0)}, {}, &lin);
  ASSERT_NE(plain.prior, nullptr);
  ASSERT_NE(fej.prior, nullptr);
  EXPECT_EQ(fej.prior->linearization_point().at<SE3>(X(1)).matrix(), x1_0.matrix());
  EXPECT_EQ(fej.prior->linearization_point().at<SE3>(X(2)).matrix(), values.at<SE3>(X(2)).matrix());
  EXPECT_LT((fej.prior->Hessian() - plain.prior->Hessian()).norm(),
            1e-9 * plain.prior->Hessian().norm());
  const std::vector<Key> kept = {X(1), X(2)};
  const DenseLinearSystem a = LinearizeDense({plain.prior}, values, kept);
  const DenseLinearSystem b = LinearizeDense({fej.prior}, values, kept);
  EXPECT_LT((a.b - b.b).norm(), 1e-9 * std::max(1.0, a.b.norm()));
  EXPECT_GT(a.b.norm(), 1e-3);
}

TEST(MarginalizerTest, UnconstrainedDirectionsAreDroppedNotInverted) {
  // x1 appears only through the first rows of a rank-2 factor: H_MM is singular.
  Values values;
  values.Insert(X(0), Eigen::Vector3d(1, 2, 3));
  values.Insert(X(1), Eigen::Vector3d(0, 0, 0));
  FactorGraph g;
  g.Emplace<PriorFactor<Eigen::Vector3d>>(X(0), Eigen::Vector3d::Zero(), NoiseModel::Unit(3));
  Eigen::Matrix3d B = Eigen::Matrix3d::Identity();
  B(2, 2) = 0.0;
  g.Emplace<LinearFactor>(X(0), X(1), Eigen::Matrix3d::Identity(), B, Eigen::Vector3d::Zero(), 1.0);
  const MarginalizationResult res = Marginalize(g, values, {X(1)});
  EXPECT_EQ(res.eliminated_rank, 2);
  ASSERT_NE(res.prior, nullptr);
  EXPECT_TRUE(res.prior->Hessian().allFinite());
  EXPECT_THROW(Marginalize(g, values, {X(9)}), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
