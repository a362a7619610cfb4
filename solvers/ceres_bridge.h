// The Ceres bridge: solve any dvio FactorGraph with Ceres (Agarwal, Mierle et al.,
// "Ceres Solver", 2.1), for cross-checking dvio's own solvers and as the benchmark baseline.
//
// Parameterization (the choice that makes both solvers see the SAME problem):
//  * every variable is a Ceres parameter block in its ambient coordinates:
//      SE3 -> [qx qy qz qw tx ty tz] (7), SE2 -> [theta x y] (3), vectors/biases -> as is;
//  * a ceres::Manifold per type whose Plus IS dvio's retraction (graph/variables.h):
//      SE3: q <- q (x) Exp(dtheta), t <- t + R dt;  SE2: theta += dtheta, p += R dp;
//  * the cost function returns the factor's whitened residual S r and the AMBIENT Jacobians
//      J_ambient = J_tangent * P^+,   P = PlusJacobian(x) (ambient x tangent),
//    with P^+ its pseudo-inverse: for SE3, P = diag(0.5 Q(q), R) with Q(q)^T Q(q) = I, so
//    P^+ = diag(2 Q(q)^T, R^T) exactly. Ceres forms J_ambient * P = J_tangent (P^+ P = I),
//    i.e. it works with exactly dvio's tangent Jacobians.
//  * a factor's robust kernel becomes a ceres::LossFunction with the same rho(s), so both
//    minimize the same cost sum 0.5 rho(|S r|^2). (Ceres applies its own second-order
//    "Triggs" correction; the optimum is the same.)
//  * constant keys -> SetParameterBlockConstant.
// First-estimate Jacobians (FirstEstimateFactor, a MarginalPriorFactor's x0) are not used by
// the bridge: it differentiates every factor at the current estimate.
#pragma once

#include <ceres/ceres.h>

#include <memory>
#include <set>

#include "dvio/graph/factor_graph.h"
#include "dvio/graph/values.h"
#include "dvio/solvers/optimizer.h"

namespace dvio {

class SE3Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
  // P^+ (6 x 7, row-major): the tangent-to-ambient Jacobian conversion used by the bridge.
  static void PlusJacobianPseudoInverse(const double* x, double* jacobian);
};

class SE2Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 3; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

// A ceres::CostFunction evaluating one dvio factor on ambient parameter blocks.
class FactorCostFunction final : public ceres::CostFunction {
 public:
  FactorCostFunction(std::shared_ptr<const Factor> factor, const Values& prototype);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::shared_ptr<const Factor> factor_;
  std::vector<int> types_;                   // Variable index of each key
  mutable Values scratch_values_;            // this factor's keys (one residual block:
                                             // Ceres never evaluates it concurrently)
  mutable std::vector<std::vector<double>> tangent_jacobians_;
  mutable std::vector<double*> tangent_ptrs_;
};

// Ambient coordinates of a variable, and back.
std::vector<double> ToAmbient(const Variable& v);
Variable FromAmbient(const Variable& prototype, const double* ambient);

// The problem and its storage, built once from a graph.
class CeresProblem {
 public:
  CeresProblem(const FactorGraph& graph, const Values& values,
               const std::set<Key>& constant_keys = {});
  ceres::Problem& problem() { return *problem_; }
  // Copies the parameter blocks back into `values`.
  void CopyTo(Values* values) const;

 private:
  std::map<Key, std::vector<double>> storage_;
  Values prototype_;
  std::unique_ptr<ceres::Problem> problem_;
};

// Ceres' Solver::Options matching OptimizerOptions: LM, SPARSE_NORMAL_CHOLESKY on
// SuiteSparse (dense options.linear_solver -> DENSE_QR), the same tolerances, the same
// initial damping (trust region radius 1 / initial_lambda) and diagonal clamps, 1 thread.
ceres::Solver::Options CeresOptionsFrom(const OptimizerOptions& options);

// Solves with Ceres and returns the iterations in dvio's summary format (gain ratio =
// Ceres' relative_decrease, lambda = 1 / trust_region_radius).
OptimizerSummary SolveWithCeres(const FactorGraph& graph, const OptimizerOptions& options,
                                const std::set<Key>& constant_keys, Values* values,
                                ceres::Solver::Summary* ceres_summary = nullptr);

}  // namespace dvio
