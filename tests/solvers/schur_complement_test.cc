// The Schur complement reproduces the kept part of the full Gauss-Newton solution.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/jacobian_checker.h"
#include "dvio/solvers/schur_complement.h"

namespace dvio {
namespace {

TEST(SchurComplement, ReducedSolveEqualsFullSolve) {
  FactorGraph graph;
  Values values;
  const NoiseModel n6 = NoiseModel::Isotropic(6, 0.1);
  for (int i = 0; i < 6; ++i) {
    values.Insert(X(i), SE3::Exp(SE3::Tangent::Constant(0.1 * i)));
    values.Insert(L(i), Eigen::Vector3d(i, 1, 2));
    if (i > 0) graph.Emplace<BetweenFactor<SE3>>(X(i - 1), X(i), SE3(), n6);
    graph.Emplace<BetweenFactor<Eigen::Vector3d>>(L(i), L((i + 1) % 6), Eigen::Vector3d(1, 0, 0),
                                                  NoiseModel::Isotropic(3, 0.2));
  }
  graph.Emplace<PriorFactor<SE3>>(X(0), SE3(), n6);
  graph.Emplace<PriorFactor<Eigen::Vector3d>>(L(0), Eigen::Vector3d::Zero(), NoiseModel::Isotropic(3, 1.0));
  values = RandomlyPerturbed(values, 0.3, 5);
  BlockSparseSystem system(graph, values);
  system.Linearize(values);
  const Eigen::VectorXd full = system.DenseHessian().ldlt().solve(system.rhs());
  const ReducedSystem r = SchurComplement(system, {X(2), X(3), L(4)});
  EXPECT_EQ(r.keys.size(), 9u);
  const Eigen::VectorXd reduced = r.H.ldlt().solve(r.b);
  for (size_t k = 0; k < r.keys.size(); ++k) {
    const int v = system.IndexOf(r.keys[k]);
    EXPECT_LE((reduced.segment(r.offsets[k], r.dims[k]) - full.segment(system.offset(v), r.dims[k])).norm(),
              1e-9 * full.norm())
        << r.keys[k];
  }
  EXPECT_THROW(SchurComplement(system, {Key('q', 1)}), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
