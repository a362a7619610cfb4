// Factors: the one thing a user of dvio writes.
//
// To add a factor, derive from SizedFactor<kResidualDim, Types...> and implement ONE method
// that returns the unwhitened residual and fills fixed-size Jacobians through nullable
// pointers (Jacobians with respect to the tangent coordinates of graph/conventions.h):
//
//   class MyFactor : public SizedFactor<3, SE3, Eigen::Vector3d> {
//    public:
//     MyFactor(Key x, Key v, NoiseModel noise) : SizedFactor({x, v}, std::move(noise)) {}
//     Residual Evaluate(const SE3& T_w_b, const Eigen::Vector3d& v_w,
//                       Jacobian<SE3>* d_res_d_T, Jacobian<Eigen::Vector3d>* d_res_d_v)
//         const override;   // Jacobian<SE3> is 3x6, Jacobian<Vector3d> is 3x3
//   };
//
// The base owns the keys, the noise model (whitening) and the robust kernel (IRLS
// reweighting); a factor is immutable once built (graphs share it), and first-estimate
// Jacobians are a wrapper (graph/first_estimate_factor.h); graph/jacobian_checker.h checks any factor against
// central differences through the optimizer's retraction and names the wrong block.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dvio/graph/key.h"
#include "dvio/graph/noise_model.h"
#include "dvio/graph/robust_kernel.h"
#include "dvio/graph/values.h"

namespace dvio {

class Factor {
 public:
  Factor(std::vector<Key> keys, NoiseModel noise,
         std::shared_ptr<const RobustKernel> kernel = nullptr);
  virtual ~Factor() = default;

  const std::vector<Key>& keys() const { return keys_; }
  size_t size() const { return keys_.size(); }
  int residual_dim() const { return noise_.dim(); }
  const NoiseModel& noise_model() const { return noise_; }
  const RobustKernel* robust_kernel() const { return kernel_.get(); }
  // The same kernel, shared: a factor derived from this one (a re-integrated copy, a
  // FirstEstimateFactor) holds the one kernel instead of a copy of its own.
  const std::shared_ptr<const RobustKernel>& shared_robust_kernel() const { return kernel_; }
  // Tangent dimension of the i-th variable.
  virtual int variable_dim(size_t i) const = 0;
  // A short name for messages, e.g. "BetweenFactor<SE3>".
  virtual std::string Name() const = 0;

  // The unwhitened residual r(x) into residual[0 .. residual_dim()), and for each i with
  // jacobians != nullptr and jacobians[i] != nullptr, d r / d delta_i as a column-major
  // residual_dim() x variable_dim(i) block. Implemented by SizedFactor.
  virtual void EvaluateUnwhitened(const Values& values, double* residual,
                                  double* const* jacobians) const = 0;
  // The same at the point that takes each key's value from `primary` where it holds the key,
  // else from `fallback` (a FirstEstimateFactor's mixed point of first and current
  // estimates). SizedFactor reads the two directly (no allocation); this default builds the
  // merged Values.
  virtual void EvaluateUnwhitenedAt(const Values& primary, const Values& fallback,
                                    double* residual, double* const* jacobians) const;

  // Whitened and robustly reweighted residual and Jacobians (same layout), ready for
  // Gauss-Newton: with e = S r and s = |e|^2, both are scaled by sqrt(rho'(s)).
  // With a fixed linearization point the Jacobians come from it, the residual from `values`.
  // Returns the cost 0.5 rho(s) at `values`.
  double Linearize(const Values& values, double* residual, double* const* jacobians) const;

  // Cost 0.5 rho(|S r|^2) (0.5 |S r|^2 without a kernel).
  double Error(const Values& values) const;
  Eigen::VectorXd UnwhitenedResidual(const Values& values) const;
  Eigen::VectorXd WhitenedResidual(const Values& values) const;

  // True for a factor that is linear about a point of its own (a MarginalPriorFactor): its
  // Jacobians come from that point, its residual from the current estimate. First-estimate
  // Jacobians for any other factor: wrap it (graph/first_estimate_factor.h); a factor is
  // never changed after construction, so a graph can share it.
  bool has_fixed_linearization_point() const { return linearization_point_.has_value(); }

 protected:
  // For a derived factor's constructor only (see has_fixed_linearization_point): from then
  // on Jacobians are evaluated at these values of this factor's keys.
  void FixLinearizationPoint(const Values& values);
  // The point FixLinearizationPoint kept (this factor's keys only); requires
  // has_fixed_linearization_point().
  const Values& fixed_linearization_point() const { return *linearization_point_; }

 private:
  std::vector<Key> keys_;
  NoiseModel noise_;
  std::shared_ptr<const RobustKernel> kernel_;
  std::optional<Values> linearization_point_;
};

namespace internal {
// Reads the value a factor declared as type T from a Variable, with a clear error; with a
// `fallback`, from it for a key `values` does not hold (Factor::EvaluateUnwhitenedAt).
template <typename T>
typename VariableTraits<T>::Value FetchValue(const Values& values, Key key,
                                             const Values* fallback = nullptr) {
  using Stored = typename VariableTraits<T>::Stored;
  const Values& source = fallback != nullptr && !values.contains(key) ? *fallback : values;
  const Stored& stored = source.at<Stored>(key);
  if constexpr (std::is_same_v<Stored, Eigen::VectorXd> &&
                !std::is_same_v<typename VariableTraits<T>::Value, Eigen::VectorXd>) {
    if (stored.size() != VariableTraits<T>::kDim) {
      throw std::invalid_argument("factor expects " + key.ToString() + " of size " +
                                  std::to_string(VariableTraits<T>::kDim) + ", it has " +
                                  std::to_string(stored.size()));
    }
  }
  return typename VariableTraits<T>::Value(stored);
}
}  // namespace internal

// The typed factor base: residual dimension and variable types fixed at compile time.
template <int kResidualDim, typename... Types>
class SizedFactor : public Factor {
 public:
  static constexpr int kNumVariables = sizeof...(Types);
  static constexpr int kDimResidual = kResidualDim;
  using Residual = Eigen::Matrix<double, kResidualDim, 1>;
  template <typename T>
  using Jacobian = Eigen::Matrix<double, kResidualDim, VariableTraits<T>::kDim>;

  SizedFactor(const std::array<Key, sizeof...(Types)>& keys, NoiseModel noise,
              std::shared_ptr<const RobustKernel> kernel = nullptr)
      : Factor(std::vector<Key>(keys.begin(), keys.end()), std::move(noise), std::move(kernel)) {
    if (noise_model().dim() != kResidualDim) {
      throw std::invalid_argument("SizedFactor: noise model has dim " +
                                  std::to_string(noise_model().dim()) + ", residual has " +
                                  std::to_string(kResidualDim));
    }
  }

  // THE method to implement: unwhitened residual; fill each non-null Jacobian.
  virtual Residual Evaluate(const typename VariableTraits<Types>::Value&... values,
                            Jacobian<Types>*... jacobians) const = 0;

  int variable_dim(size_t i) const final {
    static constexpr std::array<int, sizeof...(Types)> kDims{VariableTraits<Types>::kDim...};
    return kDims[i];
  }

  void EvaluateUnwhitened(const Values& values, double* residual,
                          double* const* jacobians) const final {
    EvaluateImpl(values, nullptr, residual, jacobians, std::index_sequence_for<Types...>{});
  }
  void EvaluateUnwhitenedAt(const Values& primary, const Values& fallback, double* residual,
                            double* const* jacobians) const final {
    EvaluateImpl(primary, &fallback, residual, jacobians, std::index_sequence_for<Types...>{});
  }

 private:
  template <size_t... I>
  void EvaluateImpl(const Values& values, const Values* fallback, double* residual,
                    double* const* jacobians, std::index_sequence<I...>) const {
    std::tuple<Jacobian<Types>...> blocks;
    const bool want[] = {jacobians != nullptr && jacobians[I] != nullptr...};
    const Residual r = Evaluate(internal::FetchValue<Types>(values, keys()[I], fallback)...,
                                (want[I] ? &std::get<I>(blocks) : nullptr)...);
    Eigen::Map<Residual> residual_out(residual);
    residual_out = r;
    ((want[I] ? (void)(Eigen::Map<Jacobian<Types>>(jacobians[I]) = std::get<I>(blocks))
              : (void)0),
     ...);
  }
};

}  // namespace dvio
