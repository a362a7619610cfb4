#include "dvio/graph/first_estimate_factor.h"

#include <array>
#include <stdexcept>
#include <vector>

namespace dvio {

namespace {
const Factor& NonNull(const std::shared_ptr<const Factor>& factor) {
  if (!factor) throw std::invalid_argument("FirstEstimateFactor: null factor");
  return *factor;
}
}  // namespace

FirstEstimateFactor::FirstEstimateFactor(std::shared_ptr<const Factor> factor,
                                         const Values& first_estimates)
    : Factor(NonNull(factor).keys(), NonNull(factor).noise_model(),
             NonNull(factor).shared_robust_kernel()),
      factor_(std::move(factor)) {
  if (factor_->has_fixed_linearization_point()) {
    throw std::invalid_argument("FirstEstimateFactor: " + factor_->Name() +
                                " has a fixed linearization point of its own");
  }
  all_keys_fixed_ = true;
  for (Key key : keys()) {
    if (first_estimates.contains(key)) {
      first_estimates_.Insert(key, first_estimates.variable(key));
    } else {
      all_keys_fixed_ = false;
    }
  }
  if (first_estimates_.empty()) {
    throw std::invalid_argument("FirstEstimateFactor: no first estimate for any key of " +
                                factor_->Name());
  }
}

void FirstEstimateFactor::EvaluateUnwhitened(const Values& values, double* residual,
                                             double* const* jacobians) const {
  if (jacobians != nullptr) {
    // The residual at the first estimates is not used; a stack buffer for the usual sizes.
    std::array<double, 64> stack_scratch;
    std::vector<double> heap_scratch;
    double* scratch = stack_scratch.data();
    if (residual_dim() > static_cast<int>(stack_scratch.size())) {
      heap_scratch.resize(static_cast<size_t>(residual_dim()));
      scratch = heap_scratch.data();
    }
    if (all_keys_fixed_) {
      factor_->EvaluateUnwhitened(first_estimates_, scratch, jacobians);
    } else {
      // The first estimates where there is one, else the current values (no merged copy).
      factor_->EvaluateUnwhitenedAt(first_estimates_, values, scratch, jacobians);
    }
  }
  factor_->EvaluateUnwhitened(values, residual, nullptr);
}

std::shared_ptr<const Factor> WithFirstEstimates(std::shared_ptr<const Factor> factor,
                                                 const Values& first_estimates) {
  if (!factor || factor->has_fixed_linearization_point()) return factor;
  for (Key key : factor->keys()) {
    if (first_estimates.contains(key)) {
      return std::make_shared<FirstEstimateFactor>(std::move(factor), first_estimates);
    }
  }
  return factor;
}

}  // namespace dvio
