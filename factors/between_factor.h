// BetweenFactor<T>: a measured relative value between two variables,
// poses: r = measured.Local(T_w_i^-1 T_w_j) (factors/pose_residuals.h);
// vectors: r = (x_j - x_i) - measured.
#pragma once

#include <string>
#include <type_traits>

#include "dvio/factors/pose_residuals.h"
#include "dvio/graph/factor.h"

namespace dvio {

template <typename T>
class BetweenFactor final : public SizedFactor<VariableTraits<T>::kDim, T, T> {
  using Base = SizedFactor<VariableTraits<T>::kDim, T, T>;

 public:
  using Value = typename VariableTraits<T>::Value;
  using typename Base::Residual;
  template <typename U>
  using Jacobian = typename Base::template Jacobian<U>;

  BetweenFactor(Key key_i, Key key_j, const Value& measured, NoiseModel noise,
                std::shared_ptr<const RobustKernel> kernel = nullptr)
      : Base({key_i, key_j}, std::move(noise), std::move(kernel)), measured_(measured) {}

  Residual Evaluate(const Value& x_i, const Value& x_j, Jacobian<T>* d_res_d_x_i,
                    Jacobian<T>* d_res_d_x_j) const override {
    if constexpr (std::is_same_v<T, SE3> || std::is_same_v<T, SE2>) {
      return PoseBetweenResidual(measured_, x_i, x_j, d_res_d_x_i, d_res_d_x_j);
    } else if constexpr (std::is_same_v<T, ImuBias>) {
      if (d_res_d_x_i) *d_res_d_x_i = -Jacobian<T>::Identity();
      if (d_res_d_x_j) d_res_d_x_j->setIdentity();
      return x_j.vector() - x_i.vector() - measured_.vector();
    } else {
      if (d_res_d_x_i) *d_res_d_x_i = -Jacobian<T>::Identity();
      if (d_res_d_x_j) d_res_d_x_j->setIdentity();
      return x_j - x_i - measured_;
    }
  }

  std::string Name() const override {
    return std::string("BetweenFactor<") + VariableTraits<T>::Name() + ">";
  }
  const Value& measured() const { return measured_; }

 private:
  Value measured_;
};

}  // namespace dvio
