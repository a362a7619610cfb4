#include "dvio/graph/factor.h"

#include <cmath>
#include <stdexcept>

namespace dvio {

Factor::Factor(std::vector<Key> keys, NoiseModel noise, std::shared_ptr<const RobustKernel> kernel)
    : keys_(std::move(keys)), noise_(std::move(noise)), kernel_(std::move(kernel)) {
  if (keys_.empty()) throw std::invalid_argument("Factor: needs at least one key");
}

void Factor::FixLinearizationPoint(const Values& values) {
  Values point;
  for (Key key : keys_) point.Insert(key, values.variable(key));
  linearization_point_ = std::move(point);
}

double Factor::Linearize(const Values& values, double* residual, double* const* jacobians) const {
  const int m = residual_dim();
  if (linearization_point_ && jacobians != nullptr) {
    std::vector<double> scratch(m);
    EvaluateUnwhitened(*linearization_point_, scratch.data(), jacobians);
    EvaluateUnwhitened(values, residual, nullptr);
  } else {
    EvaluateUnwhitened(values, residual, jacobians);
  }
  noise_.WhitenInPlace(residual);
  Eigen::Map<Eigen::VectorXd> e(residual, m);
  const double s = e.squaredNorm();
  double scale = 1.0;
  double cost = 0.5 * s;
  if (kernel_) {
    const RobustValue rv = kernel_->Evaluate(s);
    cost = 0.5 * rv.rho;
    scale = std::sqrt(std::max(rv.drho, 0.0));
    e *= scale;
  }
  if (jacobians != nullptr) {
    for (size_t i = 0; i < keys_.size(); ++i) {
      if (jacobians[i] == nullptr) continue;
      const int n = variable_dim(i);
      noise_.WhitenJacobianInPlace(jacobians[i], n);
      if (scale != 1.0) Eigen::Map<Eigen::MatrixXd>(jacobians[i], m, n) *= scale;
    }
  }
  return cost;
}

Eigen::VectorXd Factor::UnwhitenedResidual(const Values& values) const {
  Eigen::VectorXd r(residual_dim());
  EvaluateUnwhitened(values, r.data(), nullptr);
  return r;
}

Eigen::VectorXd Factor::WhitenedResidual(const Values& values) const {
  Eigen::VectorXd r = UnwhitenedResidual(values);
  noise_.WhitenInPlace(r.data());
  return r;
}

double Factor::Error(const Values& values) const {
  const double s = WhitenedResidual(values).squaredNorm();
  return kernel_ ? 0.5 * kernel_->Evaluate(s).rho : 0.5 * s;
}

}  // namespace dvio
