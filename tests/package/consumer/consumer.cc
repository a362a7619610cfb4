// A user's program against dvio: checks the user's own factor (graph/factor.h beside this
// file) with dvio's Jacobian checker, then solves a small 3D pose graph (a noisy odometry
// loop of 24 poses with a position factor on every 4th) with dvio's Levenberg-Marquardt.
// Exit 0 only if the Jacobians pass, LM converges, lowers the cost and brings the poses
// closer to the truth than the odometry initialization.
#include <cmath>
#include <cstdio>
#include <random>

#include <dvio/factors/between_factor.h>
#include <dvio/graph/factor_graph.h>
#include <dvio/graph/jacobian_checker.h>
#include <dvio/solvers/optimizer.h>

#include "graph/factor.h"

namespace {

double PositionRmse(const dvio::Values& values, const std::vector<dvio::SE3>& truth) {
  double sum = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    sum += (values.at<dvio::SE3>(dvio::X(i)).translation() - truth[i].translation()).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(truth.size()));
}

}  // namespace

int main() {
  int failures = 0;
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto noise3 = [&](double sigma) -> Eigen::Vector3d {
    return Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)) * sigma;
  };

  // 1. The user's factor through dvio's Jacobian checker, at random poses with large residuals.
  for (int trial = 0; trial < 5; ++trial) {
    dvio::Values x;
    x.Insert(dvio::X(0), dvio::SE3(dvio::SO3::Exp(noise3(1.0)), noise3(3.0)));
    const user::PositionFactor factor(dvio::X(0), noise3(3.0), dvio::NoiseModel::Isotropic(3, 0.5));
    const dvio::JacobianCheckReport report = dvio::CheckJacobians(factor, x);
    if (!report.ok) {
      std::printf("FAIL jacobians: %s\n", report.ToString().c_str());
      ++failures;
    }
  }

  // 2. A loop of poses: truth on a circle, odometry with noise, positions on every 4th pose.
  const int n = 24;
  std::vector<dvio::SE3> truth;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    truth.emplace_back(dvio::SO3::Exp(Eigen::Vector3d(0, 0, a + M_PI / 2)),
                       Eigen::Vector3d(5 * std::cos(a), 5 * std::sin(a), 0.1 * i));
  }
  dvio::FactorGraph graph;
  dvio::Values values;
  dvio::SE3 T_w_b = truth[0];
  values.Insert(dvio::X(0), T_w_b);
  for (int i = 0; i + 1 < n; ++i) {
    const dvio::SE3 T_i_j = truth[i].inverse() * truth[i + 1];
    const dvio::SE3 measured(T_i_j.rotation() * dvio::SO3::Exp(noise3(0.02)), T_i_j.translation() + noise3(0.05));
    graph.Emplace<dvio::BetweenFactor<dvio::SE3>>(dvio::X(i), dvio::X(i + 1), measured,
                                                   dvio::NoiseModel::Diagonal((Eigen::VectorXd(6) << 0.02, 0.02, 0.02, 0.05, 0.05, 0.05).finished()));
    T_w_b = T_w_b * measured;
    values.Insert(dvio::X(i + 1), T_w_b);
  }
  for (int i = 0; i < n; i += 4) {
    graph.Emplace<user::PositionFactor>(dvio::X(i), truth[i].translation() + noise3(0.05),
                                        dvio::NoiseModel::Isotropic(3, 0.05));
  }
  const double rmse_before = PositionRmse(values, truth);
  dvio::OptimizerOptions options;  // Levenberg-Marquardt, CHOLMOD
  dvio::Optimizer optimizer(graph, options);
  const dvio::OptimizerSummary summary = optimizer.Optimize(&values);
  const double rmse_after = PositionRmse(values, truth);
  std::printf("LM: %zu iterations, cost %.6g -> %.6g (%s); position rmse %.4f -> %.4f m\n",
              summary.iterations.size(), summary.initial_cost, summary.final_cost,
              summary.termination.c_str(), rmse_before, rmse_after);
  if (!summary.converged || !(summary.final_cost < summary.initial_cost)) {
    std::printf("FAIL: LM did not converge to a lower cost\n");
    ++failures;
  }
  if (!(rmse_after < 0.5 * rmse_before) || !(rmse_after < 0.1)) {
    std::printf("FAIL: the solution is not closer to the truth\n");
    ++failures;
  }
  std::printf("objective: %.17g\n", summary.final_cost);
  std::printf(failures == 0 ? "consumer: ok\n" : "consumer: %d failures\n", failures);
  return failures == 0 ? 0 : 1;
}
