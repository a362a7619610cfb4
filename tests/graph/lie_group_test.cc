// The generic invariant suite, run on every Lie group (SO3, SE3, SE2): exp/log round trip,
// hat/vee, adjoint identity, and the analytic left/right Jacobians (and inverses) against
// central differences, at random points, near zero and near pi.
#include <gtest/gtest.h>

#include <numbers>
#include <random>
#include <vector>

#include "dvio/graph/se2.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/so3.h"

namespace dvio {
namespace {

template <typename G>
typename G::Tangent RandomTangent(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n(0.0, scale);
  typename G::Tangent t;
  for (int i = 0; i < G::kDim; ++i) t(i) = n(rng);
  return t;
}

// Group matrix (for comparing elements independent of representation).
Eigen::MatrixXd M(const SO3& g) { return g.matrix(); }
Eigen::MatrixXd M(const SE3& g) { return g.matrix(); }
Eigen::MatrixXd M(const SE2& g) { return g.matrix(); }
Eigen::MatrixXd HatOf(const SO3&, const Eigen::Vector3d& t) { return SO3::Hat(t); }
Eigen::MatrixXd HatOf(const SE3&, const SE3::Tangent& t) { return SE3::Hat4(t); }
Eigen::MatrixXd HatOf(const SE2&, const SE2::Tangent& t) { return SE2::Hat(t); }

// Tangent vectors to test at: random of several magnitudes, tiny, and rotation near pi.
template <typename G>
std::vector<typename G::Tangent> TestTangents() {
  std::mt19937_64 rng(42);
  std::vector<typename G::Tangent> ts;
  for (double scale : {1e-9, 1e-5, 1e-3, 0.02, 0.3, 1.0}) {
    for (int i = 0; i < 4; ++i) ts.push_back(RandomTangent<G>(rng, scale));
  }
  ts.push_back(G::Tangent::Zero());
  // Rotation angle close to pi (but below it, where Log is unique).
  for (double eps : {1e-3, 1e-6}) {
    typename G::Tangent t = RandomTangent<G>(rng, 0.5);
    if constexpr (G::kDim == 2 || std::is_same_v<G, SE2>) {
      t(0) = std::numbers::pi - eps;
    } else {
      Eigen::Vector3d axis = t.template head<3>().normalized();
      t.template head<3>() = (std::numbers::pi - eps) * axis;
    }
    ts.push_back(t);
  }
  return ts;
}

template <typename G>
class LieGroupTest : public ::testing::Test {};
using Groups = ::testing::Types<SO3, SE3, SE2>;
TYPED_TEST_SUITE(LieGroupTest, Groups);

TYPED_TEST(LieGroupTest, ExpLogRoundTrip) {
  using G = TypeParam;
  for (const auto& t : TestTangents<G>()) {
    const G g = G::Exp(t);
    EXPECT_LT((g.Log() - t).norm(), 1e-9 * std::max(1.0, t.norm())) << t.transpose();
    EXPECT_LT((M(G::Exp(g.Log())) - M(g)).norm(), 1e-12);
  }
}

TYPED_TEST(LieGroupTest, ExpMatchesMatrixExponential) {
  using G = TypeParam;
  for (const auto& t : TestTangents<G>()) {
    // exp of the hat matrix by scaling and squaring of a Taylor series.
    Eigen::MatrixXd X = HatOf(G(), t) / 1024.0;
    Eigen::MatrixXd E = Eigen::MatrixXd::Identity(X.rows(), X.cols());
    Eigen::MatrixXd term = E;
    for (int k = 1; k < 20; ++k) {
      term = term * X / k;
      E += term;
    }
    for (int k = 0; k < 10; ++k) E = E * E;
    Eigen::MatrixXd expected = M(G::Exp(t));
    if constexpr (std::is_same_v<G, SO3>) {
      EXPECT_LT((E - expected).norm(), 1e-9);
    } else {
      EXPECT_LT((E - expected).norm(), 1e-9 * std::max(1.0, t.norm()));
    }
  }
}

TYPED_TEST(LieGroupTest, AdjointIdentity) {
  using G = TypeParam;
  std::mt19937_64 rng(7);
  for (int i = 0; i < 10; ++i) {
    const G g = G::Exp(RandomTangent<G>(rng, 1.0));
    const auto xi = RandomTangent<G>(rng, 0.5);
    // g Exp(xi) g^-1 = Exp(Adj(g) xi)
    const G lhs = g * G::Exp(xi) * g.inverse();
    const G rhs = G::Exp(g.Adj() * xi);
    EXPECT_LT((M(lhs) - M(rhs)).norm(), 1e-10);
  }
}

TYPED_TEST(LieGroupTest, InverseAndComposition) {
  using G = TypeParam;
  std::mt19937_64 rng(8);
  for (int i = 0; i < 10; ++i) {
    const G a = G::Exp(RandomTangent<G>(rng, 1.0));
    const G b = G::Exp(RandomTangent<G>(rng, 1.0));
    EXPECT_LT((M(a * a.inverse()) - Eigen::MatrixXd::Identity(M(a).rows(), M(a).cols())).norm(),
              1e-12);
    EXPECT_LT((M(a * b) - M(a) * M(b)).norm(), 1e-12);
  }
}

TYPED_TEST(LieGroupTest, JacobiansMatchNumeric) {
  using G = TypeParam;
  constexpr int n = G::kDim;
  const double h = 1e-6;
  for (const auto& t : TestTangents<G>()) {
    Eigen::MatrixXd Jr_num(n, n), Jl_num(n, n);
    const G g = G::Exp(t);
    for (int k = 0; k < n; ++k) {
      typename G::Tangent d = G::Tangent::Zero();
      d(k) = h;
      // Exp(t + d) = Exp(t) Exp(Jr d) -> Jr d = Log(Exp(t)^-1 Exp(t + d))
      Jr_num.col(k) = ((g.inverse() * G::Exp(t + d)).Log() -
                       (g.inverse() * G::Exp(t - d)).Log()) / (2 * h);
      Jl_num.col(k) = ((G::Exp(t + d) * g.inverse()).Log() -
                       (G::Exp(t - d) * g.inverse()).Log()) / (2 * h);
    }
    const Eigen::MatrixXd Jr = G::RightJacobian(t), Jl = G::LeftJacobian(t);
    EXPECT_LT((Jr - Jr_num).norm(), 1e-6) << "Jr at " << t.transpose() << "\n" << Jr << "\n" << Jr_num;
    EXPECT_LT((Jl - Jl_num).norm(), 1e-6) << "Jl at " << t.transpose() << "\n" << Jl << "\n" << Jl_num;
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    EXPECT_LT((G::RightJacobianInverse(t) * Jr - I).norm(), 1e-8) << t.transpose();
    EXPECT_LT((G::LeftJacobianInverse(t) * Jl - I).norm(), 1e-8) << t.transpose();
  }
}

TYPED_TEST(LieGroupTest, RetractLocalRoundTrip) {
  using G = TypeParam;
  std::mt19937_64 rng(9);
  for (int i = 0; i < 10; ++i) {
    const G a = G::Exp(RandomTangent<G>(rng, 1.0));
    const auto d = RandomTangent<G>(rng, 0.3);
    EXPECT_LT((a.Local(a.Retract(d)) - d).norm(), 1e-10);
    const G b = G::Exp(RandomTangent<G>(rng, 1.0));
    EXPECT_LT((M(a.Retract(a.Local(b))) - M(b)).norm(), 1e-10);
  }
}

TEST(SO3Test, HatVee) {
  const Eigen::Vector3d v(0.3, -1.2, 2.0), w(-0.7, 0.1, 0.4);
  EXPECT_LT((SO3::Vee(SO3::Hat(v)) - v).norm(), 1e-15);
  EXPECT_LT((SO3::Hat(v) * w - v.cross(w)).norm(), 1e-15);
}

TEST(SO3Test, LogNearPiIsAccurate) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  for (double eps : {1e-4, 1e-8, 0.0}) {
    const double angle = std::numbers::pi - eps;
    const Eigen::Vector3d phi = SO3::Exp(angle * axis).Log();
    EXPECT_NEAR(phi.norm(), angle, 1e-9);
    EXPECT_LT(std::abs(std::abs(phi.normalized().dot(axis)) - 1.0), 1e-9);
  }
}

TEST(SO3Test, RightJacobianInverseFiniteAtPi) {
  const Eigen::Vector3d phi = std::numbers::pi * Eigen::Vector3d(0, 0, 1);
  EXPECT_TRUE(SO3::RightJacobianInverse(phi).allFinite());
  EXPECT_LT((SO3::RightJacobianInverse(phi) * SO3::RightJacobian(phi) -
             Eigen::Matrix3d::Identity()).norm(), 1e-10);
}

TEST(SE3Test, ActionAndMatrixAgree) {
  const SE3 T(SO3::Exp(Eigen::Vector3d(0.1, 0.2, -0.3)), Eigen::Vector3d(1, 2, 3));
  const Eigen::Vector3d p(0.5, -1, 2);
  EXPECT_LT((T * p - (T.matrix() * p.homogeneous()).head<3>()).norm(), 1e-14);
  EXPECT_LT((SE3::FromMatrix(T.matrix()).matrix() - T.matrix()).norm(), 1e-14);
}

TEST(SE2Test, WrapAngle) {
  EXPECT_NEAR(SE2::WrapAngle(3 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(SE2::WrapAngle(-std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(SE2::WrapAngle(0.5), 0.5, 1e-15);
}

}  // namespace
}  // namespace dvio
