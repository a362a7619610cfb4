// Pose-graph optimization in a dozen lines: read a g2o file (or make a noisy loop), build the
// factor graph, optimize with dvio's Levenberg-Marquardt on CHOLMOD, and cross-check with the
// Ceres bridge on the same graph.
//   build/bin/pose_graph [FILE.g2o]
#include <cstdio>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/ceres_bridge.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"

int main(int argc, char** argv) {
  using namespace dvio;
  FactorGraph graph;
  Values initial;
  std::set<Key> fixed;
  if (argc > 1) {
    const G2oGraph g2o = ReadG2o(argv[1]);
    PoseGraphProblem problem = BuildPoseGraph(g2o, PoseGraphCost::kG2o);
    graph = problem.graph;
    fixed = problem.constant_keys;
    initial = InitialEstimate(g2o, g2o.num_vertices() > 0 ? PoseGraphInit::kFile : PoseGraphInit::kOdometry);
  } else {
    // A square loop of 40 poses with drifting odometry and one loop closure.
    const int n = 40;
    const SE3 step(SO3::Exp(Eigen::Vector3d(0, 0, 2 * M_PI / n)), Eigen::Vector3d(1, 0, 0));
    const NoiseModel noise = NoiseModel::Diagonal(
        (Eigen::VectorXd(6) << 0.01, 0.01, 0.01, 0.05, 0.05, 0.05).finished());
    SE3 T;
    for (int i = 0; i < n; ++i) {
      initial.Insert(X(i), T);
      const SE3 drift(SO3::Exp(Eigen::Vector3d(0.002, -0.001, 0.01)), Eigen::Vector3d(0.02, 0.01, 0));
      T = T * step * drift;
      if (i + 1 < n) graph.Emplace<BetweenFactor<SE3>>(X(i), X(i + 1), step, noise);
    }
    graph.Emplace<BetweenFactor<SE3>>(X(n - 1), X(0), step, noise);
    graph.Emplace<PriorFactor<SE3>>(X(0), SE3(), NoiseModel::Isotropic(6, 1e-3));
  }
  Values dvio_result = initial;
  OptimizerOptions options;
  options.verbose = true;
  std::printf("%s\n", OptimizerSummary::Header().c_str());
  const OptimizerSummary s = Optimizer(graph, options, fixed).Optimize(&dvio_result);
  std::printf("dvio:  cost %.10g -> %.10g in %zu iterations, %.3f s (%s)\n", s.initial_cost,
              s.final_cost, s.iterations.size(), s.total_time_s, s.termination.c_str());
  Values ceres_result = initial;
  options.verbose = false;
  const OptimizerSummary c = SolveWithCeres(graph, options, fixed, &ceres_result);
  std::printf("ceres: cost %.10g -> %.10g in %zu iterations, %.3f s\n", c.initial_cost,
              c.final_cost, c.iterations.size(), c.total_time_s);
  return 0;
}
