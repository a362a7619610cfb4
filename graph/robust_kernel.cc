#include "dvio/graph/robust_kernel.h"

#include <cmath>
#include <stdexcept>

namespace dvio {

RobustKernel::RobustKernel(double threshold) : k_(threshold) {
  if (!(threshold > 0.0) || !std::isfinite(threshold)) {
    throw std::invalid_argument("RobustKernel: threshold must be finite and > 0");
  }
}

RobustValue HuberKernel::Evaluate(double s) const {
  const double k2 = k_ * k_;
  if (s <= k2) return {s, 1.0, 0.0};
  const double r = std::sqrt(s);
  return {2.0 * k_ * r - k2, k_ / r, -0.5 * k_ / (s * r)};
}

RobustValue CauchyKernel::Evaluate(double s) const {
  const double k2 = k_ * k_;
  const double u = 1.0 + s / k2;
  return {k2 * std::log(u), 1.0 / u, -1.0 / (k2 * u * u)};
}

RobustValue TukeyKernel::Evaluate(double s) const {
  const double k2 = k_ * k_;
  if (s > k2) return {k2 / 3.0, 0.0, 0.0};
  const double u = 1.0 - s / k2;
  return {k2 / 3.0 * (1.0 - u * u * u), u * u, -2.0 * u / k2};
}

std::shared_ptr<const RobustKernel> MakeRobustKernel(const std::string& name, double threshold) {
  if (name == "none" || name.empty()) return nullptr;
  if (name == "huber") return std::make_shared<HuberKernel>(threshold);
  if (name == "cauchy") return std::make_shared<CauchyKernel>(threshold);
  if (name == "tukey") return std::make_shared<TukeyKernel>(threshold);
  throw std::invalid_argument("unknown robust kernel '" + name +
                              "' (expected none, huber, cauchy or tukey)");
}

}  // namespace dvio
