// Every CHOLMOD variant (simplicial / supernodal, each ordering, relaxed supernodes, the
// pre-permuted natural-order factorization) against the dense LDLT reference, and the
// optimizer's lagged-factorization path against always refactorizing.
#include <gtest/gtest.h>

#include "dvio/graph/block_sparse_system.h"
#include "dvio/graph/jacobian_checker.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/linear_solver.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"
#include "tests/support/factor_checks.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

std::vector<CholmodOptions> Variants() {
  std::vector<CholmodOptions> out;
  for (const char* fact : {"auto", "simplicial", "supernodal"}) {
    for (const char* ord : {"best", "amd", "metis", "nesdis"}) {
      CholmodOptions o;
      o.factorization = fact;
      o.ordering = ord;
      out.push_back(o);
    }
  }
  CholmodOptions relaxed;  // bigger supernodes
  relaxed.factorization = "supernodal";
  relaxed.nrelax = {24, 64, 128};
  relaxed.zrelax = {0.9, 0.2, 0.1};
  out.push_back(relaxed);
  CholmodOptions search;  // the AMD / METIS / NESDIS search regardless of density
  search.dense_ratio = 0.0;
  out.push_back(search);
  return out;
}

// Solves H x = b for two different value sets with the same analysis, for every variant.
void ExpectAllVariantsMatchDense(const BlockSparseSystem& system, std::vector<double> values) {
  const int n = system.dim();
  auto dense = MakeLinearSolver("dense");
  ASSERT_EQ(dense->Analyze(system.pattern()), LinearSolverStatus::kOk);
  std::vector<CholmodSolver> solvers;
  for (const CholmodOptions& o : Variants()) {
    CholmodSolver s(o);
    ASSERT_EQ(s.Analyze(system.pattern()), LinearSolverStatus::kOk)
        << o.factorization << "/" << o.ordering << ": " << s.message();
    for (int rep = 0; rep < 2; ++rep) {
      // Second pass: other values (a damped matrix) with the same symbolic analysis.
      std::vector<double> v = values;
      if (rep == 1) {
        for (int k = 0; k < n; ++k) v[system.diagonal_positions()[k]] *= 1.0 + 0.37 * (k % 5);
      }
      Eigen::VectorXd b = system.rhs();
      if (rep == 1) b += Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
      Eigen::VectorXd x_dense(n), x(n);
      ASSERT_EQ(dense->Factorize(v.data()), LinearSolverStatus::kOk);
      dense->Solve(b.data(), x_dense.data());
      ASSERT_EQ(s.Factorize(v.data()), LinearSolverStatus::kOk) << s.message();
      ASSERT_EQ(s.Solve(b.data(), x.data()), LinearSolverStatus::kOk);
      EXPECT_LE((x - x_dense).norm(), 1e-9 * x_dense.norm())
          << o.factorization << "/" << o.ordering << " pass " << rep;
    }
    EXPECT_GT(s.factor_nnz(), 0);
    EXPECT_GT(s.SolvesPerFactorization(), 0);
  }
}

Values PosesOnACircle(int n, FactorGraph* graph) {
  Values v;
  for (int i = 0; i < n; ++i) {
    const double a = 0.3 * i;
    v.Insert(X(i), SE3(SO3::Exp(Eigen::Vector3d(0.1 * i, 0, a)),
                       Eigen::Vector3d(std::cos(a), std::sin(a), 0.05 * i)));
  }
  for (int i = 0; i + 1 < n; ++i) {
    graph->Emplace<ChordalBetweenFactor3>(X(i), X(i + 1), SE3(), SeSyncWeights{2.0, 1.0});
    if (i + 7 < n) graph->Emplace<ChordalBetweenFactor3>(X(i), X(i + 7), SE3(), SeSyncWeights{1.0, 3.0});
  }
  return v;
}

TEST(CholmodVariants, AgreeWithDenseOnASyntheticGraph) {
  FactorGraph graph;
  const Values v = RandomlyPerturbed(PosesOnACircle(40, &graph), 0.5, 11);
  BlockSparseSystem system(graph, v, {X(0)});
  system.Linearize(v);
  ExpectAllVariantsMatchDense(system, system.hessian_values());
}

TEST(CholmodVariants, AgreeWithDenseOnSmallGrid3D) {
  DVIO_REQUIRE_DATA(path, "posegraph/smallGrid3D.g2o");
  const G2oGraph g = ReadG2o(path);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  const Values init = InitialEstimate(g, PoseGraphInit::kFile);
  BlockSparseSystem system(p.graph, init, p.constant_keys);
  system.Linearize(init);
  ExpectAllVariantsMatchDense(system, system.hessian_values());
}

TEST(CholmodVariants, NotPositiveDefiniteIsReportedByEveryVariant) {
  FactorGraph graph;
  const Values v = PosesOnACircle(12, &graph);
  BlockSparseSystem system(graph, v, {X(0)});
  system.Linearize(v);
  std::vector<double> bad = system.hessian_values();
  bad[system.diagonal_positions()[17]] = -5.0;
  for (const CholmodOptions& o : Variants()) {
    CholmodSolver s(o);
    ASSERT_EQ(s.Analyze(system.pattern()), LinearSolverStatus::kOk);
    EXPECT_EQ(s.Factorize(bad.data()), LinearSolverStatus::kNotPositiveDefinite)
        << o.factorization << "/" << o.ordering;
  }
}

// The lagged-factorization PCG path (default) reaches the same optimum as factorizing every
// iteration, and the same result run after run (deterministic).
TEST(Optimizer, LaggedFactorizationMatchesRefactorizingAndIsDeterministic) {
  DVIO_REQUIRE_DATA(path, "posegraph/smallGrid3D.g2o");
  const G2oGraph g = ReadG2o(path);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  const Values init = InitialEstimate(g, PoseGraphInit::kFile);
  OptimizerOptions o;
  o.function_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.max_iterations = 200;
  Values a = init, b = init, c = init;
  const auto sa = Optimizer(p.graph, o, p.constant_keys).Optimize(&a);
  const auto sc = Optimizer(p.graph, o, p.constant_keys).Optimize(&c);
  o.reuse_factorization = false;
  const auto sb = Optimizer(p.graph, o, p.constant_keys).Optimize(&b);
  EXPECT_TRUE(sa.converged && sb.converged) << sa.Report() << "\n" << sb.Report();
  int pcg = 0;
  for (const auto& it : sa.iterations) pcg += it.pcg_iterations;
  EXPECT_GT(pcg, 0) << "the lagged path was not exercised";
  EXPECT_LT(sa.num_factorizations, sb.num_factorizations);
  EXPECT_LE(std::abs(sa.final_cost - sb.final_cost), 1e-9 * sb.final_cost);
  // Bitwise identical across runs.
  ASSERT_EQ(sa.iterations.size(), sc.iterations.size());
  EXPECT_EQ(sa.final_cost, sc.final_cost);
  for (const auto& [key, v] : a) {
    EXPECT_EQ(Local(v, c.variable(key)).cwiseAbs().maxCoeff(), 0.0) << key.ToString();
  }
}

}  // namespace
}  // namespace dvio
