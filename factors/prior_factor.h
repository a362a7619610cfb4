// PriorFactor<T>: r = prior.Local(x), the deviation of x from a prior in x's tangent space
// at the prior (poses: factors/pose_residuals.h; vectors and biases: x - prior).
#pragma once

#include <string>
#include <type_traits>

#include "dvio/factors/pose_residuals.h"
#include "dvio/graph/factor.h"

namespace dvio {

template <typename T>
class PriorFactor final : public SizedFactor<VariableTraits<T>::kDim, T> {
  using Base = SizedFactor<VariableTraits<T>::kDim, T>;

 public:
  using Value = typename VariableTraits<T>::Value;
  using typename Base::Residual;
  template <typename U>
  using Jacobian = typename Base::template Jacobian<U>;

  PriorFactor(Key key, const Value& prior, NoiseModel noise,
              std::shared_ptr<const RobustKernel> kernel = nullptr)
      : Base({key}, std::move(noise), std::move(kernel)), prior_(prior) {}

  Residual Evaluate(const Value& x, Jacobian<T>* d_res_d_x) const override {
    if constexpr (std::is_same_v<T, SE3> || std::is_same_v<T, SE2>) {
      return PosePriorResidual(prior_, x, d_res_d_x);
    } else if constexpr (std::is_same_v<T, ImuBias>) {
      if (d_res_d_x) d_res_d_x->setIdentity();
      return x.vector() - prior_.vector();
    } else {
      if (d_res_d_x) d_res_d_x->setIdentity();
      return x - prior_;
    }
  }

  std::string Name() const override {
    return std::string("PriorFactor<") + VariableTraits<T>::Name() + ">";
  }
  const Value& prior() const { return prior_; }

 private:
  Value prior_;
};

}  // namespace dvio
