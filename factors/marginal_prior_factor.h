// MarginalPriorFactor: the linear prior left behind by marginalization (PAPER.md eq. 19;
// the first-estimate marginal prior of DSO, Engel et al. TPAMI 2018, sec. 2.3, and Basalt).
//
// Marginalizing states out of a Gauss-Newton system linearized at x0 leaves, on the
// remaining variables x (keys k_1..k_n, tangent dims d_1..d_n, N = sum d_i), the quadratic
//   E(dx) = c + b^T dx + 0.5 dx^T H dx,    dx = [Local(x0_1, x_1); ...; Local(x0_n, x_n)]
// (Local: the inverse of the optimizer's retraction, graph/variables.h). It is stored in
// square-root form, up to the constant c:
//   E(dx) = 0.5 |S dx + r0|^2 + const,    S^T S = H,  S^T r0 = b,
// with S (m x N) the upper Cholesky factor of H when H is well conditioned, else from the
// eigen-decomposition H = U diag(lambda) U^T keeping the m eigenvalues above the rank
// tolerance (a marginal prior can be rank deficient), S = diag(sqrt(lambda)) U^T,
// r0 = diag(1/sqrt(lambda)) U^T b. The component
// of b outside the range of H is dropped; its norm is reported (it is zero for an H, b that
// come from one linearization, since b = J^T r lies in the range of J^T J).
//
// The residual r(x) = S dx(x) + r0 (noise model: unit, already whitened). Evaluate returns
// the exact Jacobian S_i * d Local(x0_i, x_i)/d delta_i (what the Jacobian checker checks);
// the constructor fixes the linearization point at x0 (Factor::FixLinearizationPoint, a
// protected base call), so
// Gauss-Newton sees the constant first-estimate Jacobian S_i: the window's information about
// the marginalized states keeps the linearization point it was computed at, and no
// spurious information enters along unobservable directions (Huang et al., "Observability-
// based rules for designing consistent EKF SLAM estimators", IJRR 2010; Leutenegger et al.
// OKVIS, IJRR 2015, sec. IV-D). Every factor that shares a variable with this prior should
// keep its own first-estimate Jacobian for that variable to be fully consistent; the
// backend window documents what it does.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "dvio/graph/factor.h"

namespace dvio {

class MarginalPriorFactor final : public Factor {
 public:
  // Direct square-root form. `linearization_point` must hold every key; S has
  // sum_i dim(key_i) columns and r0.size() rows (>= 1).
  MarginalPriorFactor(std::vector<Key> keys, const Values& linearization_point,
                      Eigen::MatrixXd sqrt_information, Eigen::VectorXd r0);

  // From a Hessian and gradient at the linearization point (H symmetric positive
  // semi-definite, N x N; b N). Eigenvalues <= max(rank_tolerance * max(lambda),
  // absolute_tolerance) are dropped; returns nullptr if none is left (nothing to keep).
  // Throws std::invalid_argument on a non-finite or clearly indefinite H (an eigenvalue
  // below -max(indefinite_tolerance * max(lambda), absolute_tolerance)).
  // absolute_tolerance is the rounding floor of the caller's arithmetic (the marginalizer
  // passes 1e-10 * max|H| of the system before the Schur complement).
  // Fast path: when H is well conditioned (Cholesky succeeds with every pivot above the
  // tolerance) S is the upper Cholesky factor, else the eigen-decomposition form.
  static std::shared_ptr<MarginalPriorFactor> FromHessian(
      std::vector<Key> keys, const Values& linearization_point, const Eigen::MatrixXd& H,
      const Eigen::VectorXd& b, double rank_tolerance = 1e-12, double indefinite_tolerance = 1e-8,
      double absolute_tolerance = 0.0);

  int variable_dim(size_t i) const override { return dims_[i]; }
  std::string Name() const override { return "MarginalPriorFactor"; }
  void EvaluateUnwhitened(const Values& values, double* residual,
                          double* const* jacobians) const override;

  const Values& linearization_point() const { return fixed_linearization_point(); }
  const Eigen::MatrixXd& sqrt_information() const { return S_; }
  const Eigen::VectorXd& r0() const { return r0_; }
  // H = S^T S and b = S^T r0 of the stored quadratic.
  Eigen::MatrixXd Hessian() const { return S_.transpose() * S_; }
  // The same H, computed once at construction (the Gauss-Newton Hessian of this factor
  // while its linearization point is fixed; solvers/marginalizer.h LinearizeDense uses it).
  const Eigen::MatrixXd& CachedHessian() const { return H_; }
  Eigen::VectorXd Gradient() const { return S_.transpose() * r0_; }
  int total_dim() const { return static_cast<int>(S_.cols()); }
  int rank() const { return static_cast<int>(S_.rows()); }
  // |b - S^T r0|: the part of the gradient FromHessian could not represent.
  double dropped_gradient_norm() const { return dropped_gradient_norm_; }

 private:
  Eigen::MatrixXd S_;
  Eigen::VectorXd r0_;
  Eigen::MatrixXd H_;  // S^T S
  std::vector<int> dims_;
  std::vector<int> offsets_;
  double dropped_gradient_norm_ = 0.0;
};

}  // namespace dvio
