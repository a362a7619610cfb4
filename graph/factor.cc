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

namespace {

// A residual-sized buffer on the stack for the usual sizes, on the heap beyond (the
// linearizations and cost evaluations of every iteration allocate nothing). Aligned as a
// VectorXd's data, so Eigen's reductions over it peel and sum in the same order.
constexpr int kStackResidualDim = 64;
using StackResidual =
    Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kStackResidualDim, 1>;

}  // namespace

void Factor::EvaluateUnwhitenedAt(const Values& primary, const Values& fallback,
                                  double* residual, double* const* jacobians) const {
  Values point = primary;
  for (Key key : keys_) {
    if (!point.contains(key)) point.Insert(key, fallback.variable(key));
  }
  EvaluateUnwhitened(point, residual, jacobians);
}

double Factor::Linearize(const Values& values, double* residual, double* const* jacobians) const {
  const int m = residual_dim();
  if (linearization_point_ && jacobians != nullptr) {
    // The residual at the linearization point is not used.
    StackResidual stack_scratch;
    std::vector<double> heap_scratch;
    double* scratch = nullptr;
    if (m <= kStackResidualDim) {
      stack_scratch.resize(m);
      scratch = stack_scratch.data();
    } else {
      heap_scratch.resize(static_cast<size_t>(m));
      scratch = heap_scratch.data();
    }
    EvaluateUnwhitened(*linearization_point_, scratch, jacobians);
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
  // WhitenedResidual(values).squaredNorm(), through a stack buffer for the usual sizes.
  const int m = residual_dim();
  double s = 0.0;
  if (m <= kStackResidualDim) {
    StackResidual r(m);
    EvaluateUnwhitened(values, r.data(), nullptr);
    noise_.WhitenInPlace(r.data());
    s = r.squaredNorm();
  } else {
    s = WhitenedResidual(values).squaredNorm();
  }
  return kernel_ ? 0.5 * kernel_->Evaluate(s).rho : 0.5 * s;
}

}  // namespace dvio
