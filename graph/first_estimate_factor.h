// FirstEstimateFactor: first-estimate Jacobians (FEJ; Huang et al. IJRR 2010, DSO, Basalt)
// as a new factor that wraps an existing one, never as a change to a factor that others
// share. The wrapped factor's residual is evaluated at the current estimate; its Jacobians
// at the mixed point that holds, for each key with a first estimate, that estimate, and
// for the other keys the current estimate:
//   r(x) ~ r(x) + J(x_fe) delta.
// The noise model and the robust kernel are the wrapped factor's (shared, not copied), so
// the IRLS weight comes from the residual at the current estimate, as without FEJ.
//
//   auto fej = std::make_shared<FirstEstimateFactor>(factor, first_estimates);
//   graph.Add(fej);   // `factor` itself is unchanged and can stay in other graphs
//
// Only the first estimates of the wrapped factor's own keys are kept; a factor with a fixed
// linearization point of its own (a MarginalPriorFactor) is refused, it is already linear
// about its x0. The Jacobian checker does not apply to the wrapper (its Jacobians are
// deliberately not those of its residual at the current estimate); check the wrapped factor.
#pragma once

#include <memory>
#include <string>

#include "dvio/graph/factor.h"

namespace dvio {

class FirstEstimateFactor final : public Factor {
 public:
  // Throws std::invalid_argument if `factor` is null, has a fixed linearization point of
  // its own, or none of its keys is in `first_estimates`.
  FirstEstimateFactor(std::shared_ptr<const Factor> factor, const Values& first_estimates);

  int variable_dim(size_t i) const override { return factor_->variable_dim(i); }
  std::string Name() const override { return "FirstEstimate<" + factor_->Name() + ">"; }
  void EvaluateUnwhitened(const Values& values, double* residual,
                          double* const* jacobians) const override;

  const std::shared_ptr<const Factor>& wrapped() const { return factor_; }
  // The first estimates of the wrapped factor's keys that have one.
  const Values& first_estimates() const { return first_estimates_; }
  // True if every key of the factor has a first estimate (the Jacobians are constant).
  bool all_keys_fixed() const { return all_keys_fixed_; }

 private:
  std::shared_ptr<const Factor> factor_;
  Values first_estimates_;
  bool all_keys_fixed_ = false;
};

// `factor` wrapped in a FirstEstimateFactor if any of its keys is in `first_estimates`,
// else `factor` itself (a factor with its own fixed linearization point is returned as is).
std::shared_ptr<const Factor> WithFirstEstimates(std::shared_ptr<const Factor> factor,
                                                 const Values& first_estimates);

}  // namespace dvio
