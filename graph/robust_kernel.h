// Robust kernels rho(s) of the squared whitened residual norm s = |S r|^2, with the
// vocabulary of Ceres' LossFunction: Evaluate returns rho(s), rho'(s), rho''(s). A factor's
// cost is 0.5 rho(s); Gauss-Newton with IRLS (PAPER.md eq. 18, corrected) scales the
// whitened residual and Jacobian by sqrt(rho'(s)). Thresholds are in whitened units (a
// residual of k sigma is at the threshold k), so one value fits every factor type.
#pragma once

#include <memory>
#include <string>

namespace dvio {

struct RobustValue {
  double rho;    // rho(s)
  double drho;   // rho'(s), the IRLS weight
  double d2rho;  // rho''(s)
};

class RobustKernel {
 public:
  explicit RobustKernel(double threshold);
  virtual ~RobustKernel() = default;
  virtual RobustValue Evaluate(double s) const = 0;
  virtual std::string Name() const = 0;
  double threshold() const { return k_; }

 protected:
  double k_;
};

// rho = s for s <= k^2, else 2 k sqrt(s) - k^2: weight 1 inside, k/|x| outside.
class HuberKernel final : public RobustKernel {
 public:
  using RobustKernel::RobustKernel;
  RobustValue Evaluate(double s) const override;
  std::string Name() const override { return "huber"; }
};

// rho = k^2 log(1 + s/k^2).
class CauchyKernel final : public RobustKernel {
 public:
  using RobustKernel::RobustKernel;
  RobustValue Evaluate(double s) const override;
  std::string Name() const override { return "cauchy"; }
};

// rho = k^2/3 (1 - (1 - s/k^2)^3) for s <= k^2, else k^2/3 (constant: outliers get zero weight).
class TukeyKernel final : public RobustKernel {
 public:
  using RobustKernel::RobustKernel;
  RobustValue Evaluate(double s) const override;
  std::string Name() const override { return "tukey"; }
};

// "none" (nullptr), "huber", "cauchy" or "tukey"; throws std::invalid_argument otherwise.
std::shared_ptr<const RobustKernel> MakeRobustKernel(const std::string& name, double threshold);

}  // namespace dvio
