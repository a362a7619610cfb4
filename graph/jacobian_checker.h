// The Jacobian checker users run on their own factors: central differences through the
// optimizer's own retraction (graph/variables.h) compared block by block with the factor's
// analytic Jacobians, with a report that names the key and block that disagree.
//
//   Values x = ...;                         // or RandomlyPerturbed(x, 0.5, seed)
//   JacobianCheckReport report = CheckJacobians(my_factor, x);
//   EXPECT_TRUE(report.ok) << report.ToString();
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dvio/graph/factor.h"

namespace dvio {

struct JacobianCheckOptions {
  // Central-difference step in tangent coordinates (radians, metres, ...). Default 1e-6
  // balances truncation (O(step^2)) against rounding (O(eps / step)).
  double step = 1e-6;
  // A block passes if max |analytic - numeric| <= abs_tol + rel_tol * max(|numeric|, |analytic|).
  double abs_tol = 1e-6;
  double rel_tol = 1e-5;
};

struct JacobianBlockReport {
  Key key;
  size_t index = 0;           // position of the key in the factor
  double max_abs_error = 0;   // max |analytic - numeric| over the block
  double max_rel_error = 0;   // max_abs_error / max(max|numeric|, max|analytic|, 1e-300)
  bool ok = true;
  Eigen::MatrixXd analytic;   // residual_dim x variable_dim, unwhitened
  Eigen::MatrixXd numeric;
};

struct JacobianCheckReport {
  bool ok = true;
  std::string factor_name;
  Eigen::VectorXd residual;   // unwhitened, at the checked point
  std::vector<JacobianBlockReport> blocks;
  // One line per block; the matrices of failing blocks in full.
  std::string ToString() const;
};

JacobianCheckReport CheckJacobians(const Factor& factor, const Values& values,
                                   const JacobianCheckOptions& options = {});

// Numerical Jacobian of the unwhitened residual w.r.t. the index-th variable (central
// differences through Retract). The "numeric" way of writing a factor uses this.
Eigen::MatrixXd NumericalJacobian(const Factor& factor, const Values& values, size_t index,
                                  double step = 1e-6);

// Each variable retracted by a Gaussian tangent vector of standard deviation `sigma`
// (deterministic for a seed). Used to check Jacobians away from zero residual.
Values RandomlyPerturbed(const Values& values, double sigma, uint64_t seed);

}  // namespace dvio
