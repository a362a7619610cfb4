// BlockSparseSystem::MultiplySymmetric (the PCG product of the optimizer) against the dense
// Hessian, for the all-6D, all-3D fixed-size paths and the mixed-dimension path.
#include <gtest/gtest.h>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/block_sparse_system.h"
#include "dvio/graph/jacobian_checker.h"

namespace dvio {
namespace {

void ExpectProductMatchesDense(const FactorGraph& graph, const Values& values,
                               const std::set<Key>& constant = {}) {
  BlockSparseSystem system(graph, values, constant);
  system.Linearize(values);
  const int n = system.dim();
  ASSERT_GT(n, 0);
  // A damped matrix as the optimizer builds it: diagonal entries changed only.
  std::vector<double> a = system.hessian_values();
  for (int k = 0; k < n; ++k) a[system.diagonal_positions()[k]] += 0.5 + k;
  Eigen::MatrixXd dense = system.DenseHessian();
  dense.diagonal() += Eigen::VectorXd::LinSpaced(n, 0.5, 0.5 + n - 1);
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(n, -2.0, 3.0).array().sin();
  Eigen::VectorXd y(n);
  system.MultiplySymmetric(a.data(), x.data(), y.data());
  const Eigen::VectorXd expected = dense * x;
  EXPECT_LE((y - expected).norm(), 1e-12 * expected.norm());
}

TEST(BlockSparseSystem, SymmetricProductMatchesDenseForPoses) {
  FactorGraph graph;
  Values v;
  const Eigen::VectorXd sig = Eigen::VectorXd::Constant(6, 0.1);
  for (int i = 0; i < 9; ++i) {
    v.Insert(X(i), SE3::Exp((SE3::Tangent() << 0.1 * i, -0.2, 0.3, i, 1, -i).finished()));
  }
  for (int i = 0; i + 1 < 9; ++i) {
    graph.Emplace<BetweenFactor<SE3>>(X(i), X(i + 1), SE3(), NoiseModel::Diagonal(sig));
    if (i + 4 < 9) graph.Emplace<BetweenFactor<SE3>>(X(i + 4), X(i), SE3(), NoiseModel::Diagonal(sig));
  }
  ExpectProductMatchesDense(graph, RandomlyPerturbed(v, 0.3, 5), {X(0)});
}

TEST(BlockSparseSystem, SymmetricProductMatchesDenseForSE2) {
  FactorGraph graph;
  Values v;
  for (int i = 0; i < 7; ++i) v.Insert(X(i), SE2(0.2 * i, Eigen::Vector2d(i, -1)));
  for (int i = 0; i + 2 < 7; ++i) {
    graph.Emplace<BetweenFactor<SE2>>(X(i), X(i + 2), SE2(0.1, Eigen::Vector2d(1, 0)),
                                      NoiseModel::Isotropic(3, 0.2));
  }
  graph.Emplace<PriorFactor<SE2>>(X(0), SE2(), NoiseModel::Isotropic(3, 0.1));
  graph.Emplace<PriorFactor<SE2>>(X(1), SE2(), NoiseModel::Isotropic(3, 0.1));
  ExpectProductMatchesDense(graph, RandomlyPerturbed(v, 0.3, 6));
}

TEST(BlockSparseSystem, SymmetricProductMatchesDenseForMixedDimensions) {
  FactorGraph graph;
  Values v;
  for (int i = 0; i < 5; ++i) {
    v.Insert(X(i), SE3::Exp((SE3::Tangent() << 0.2, 0.1 * i, -0.3, 1, i, 2).finished()));
    v.Insert(L(i), Eigen::Vector3d(i, 2, -1));
  }
  const Eigen::VectorXd sig = Eigen::VectorXd::Constant(6, 0.2);
  for (int i = 0; i + 1 < 5; ++i) {
    graph.Emplace<BetweenFactor<SE3>>(X(i), X(i + 1), SE3(), NoiseModel::Diagonal(sig));
    graph.Emplace<BetweenFactor<Eigen::Vector3d>>(L(i + 1), L(i), Eigen::Vector3d(1, 0, 0),
                                                  NoiseModel::Isotropic(3, 0.3));
  }
  graph.Emplace<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Isotropic(6, 0.1));
  graph.Emplace<PriorFactor<Eigen::Vector3d>>(L(0), Eigen::Vector3d::Zero(),
                                              NoiseModel::Isotropic(3, 0.1));
  ExpectProductMatchesDense(graph, RandomlyPerturbed(v, 0.3, 7));
}

}  // namespace
}  // namespace dvio
