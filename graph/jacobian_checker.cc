#include "dvio/graph/jacobian_checker.h"

#include <algorithm>
#include <random>
#include <sstream>

namespace dvio {

Eigen::MatrixXd NumericalJacobian(const Factor& factor, const Values& values, size_t index,
                                  double step) {
  const Key key = factor.keys().at(index);
  const int m = factor.residual_dim();
  const int n = factor.variable_dim(index);
  const Variable& x0 = values.variable(key);
  if (TangentDim(x0) != n) {
    throw std::invalid_argument("NumericalJacobian: " + key.ToString() + " has dim " +
                                std::to_string(TangentDim(x0)) + ", factor expects " +
                                std::to_string(n));
  }
  Eigen::MatrixXd J(m, n);
  Values perturbed = values;
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd r_plus(m), r_minus(m);
  for (int k = 0; k < n; ++k) {
    delta.setZero();
    delta(k) = step;
    perturbed.InsertOrAssign(key, Retract(x0, delta.data()));
    factor.EvaluateUnwhitened(perturbed, r_plus.data(), nullptr);
    delta(k) = -step;
    perturbed.InsertOrAssign(key, Retract(x0, delta.data()));
    factor.EvaluateUnwhitened(perturbed, r_minus.data(), nullptr);
    J.col(k) = (r_plus - r_minus) / (2.0 * step);
  }
  return J;
}

JacobianCheckReport CheckJacobians(const Factor& factor, const Values& values,
                                   const JacobianCheckOptions& options) {
  JacobianCheckReport report;
  report.factor_name = factor.Name();
  const int m = factor.residual_dim();
  const size_t k = factor.size();
  std::vector<Eigen::MatrixXd> analytic(k);
  std::vector<double*> pointers(k);
  for (size_t i = 0; i < k; ++i) {
    analytic[i].setZero(m, factor.variable_dim(i));
    pointers[i] = analytic[i].data();
  }
  report.residual.resize(m);
  factor.EvaluateUnwhitened(values, report.residual.data(), pointers.data());
  for (size_t i = 0; i < k; ++i) {
    JacobianBlockReport block;
    block.key = factor.keys()[i];
    block.index = i;
    block.analytic = analytic[i];
    block.numeric = NumericalJacobian(factor, values, i, options.step);
    const double scale = std::max({block.numeric.cwiseAbs().maxCoeff(),
                                   block.analytic.cwiseAbs().maxCoeff(), 1e-300});
    block.max_abs_error = (block.analytic - block.numeric).cwiseAbs().maxCoeff();
    block.max_rel_error = block.max_abs_error / scale;
    block.ok = block.analytic.allFinite() &&
               block.max_abs_error <= options.abs_tol + options.rel_tol * scale;
    report.ok = report.ok && block.ok;
    report.blocks.push_back(std::move(block));
  }
  return report;
}

std::string JacobianCheckReport::ToString() const {
  std::ostringstream os;
  os << factor_name << ": " << (ok ? "OK" : "FAILED") << ", |r| = " << residual.norm() << "\n";
  for (const auto& b : blocks) {
    os << "  d_res_d_" << b.key << " (block " << b.index << "): max abs err " << b.max_abs_error
       << ", max rel err " << b.max_rel_error << (b.ok ? "" : "  <-- WRONG") << "\n";
    if (!b.ok) {
      os << "    analytic:\n" << b.analytic << "\n    numeric:\n" << b.numeric << "\n";
    }
  }
  return os.str();
}

Values RandomlyPerturbed(const Values& values, double sigma, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  Values out;
  for (const auto& [key, v] : values) {
    Eigen::VectorXd d(TangentDim(v));
    for (int i = 0; i < d.size(); ++i) d(i) = normal(rng);
    out.Insert(key, Retract(v, d.data()));
  }
  return out;
}

}  // namespace dvio
