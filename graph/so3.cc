// SO(3) maths; see so3.h for the references.
#include "dvio/graph/so3.h"

#include <cmath>

namespace dvio {
namespace {
// Below this angle the closed forms lose digits to cancellation; Taylor series take over.
constexpr double kSmallAngle = 1e-2;
}  // namespace

SO3::SO3(const Eigen::Quaterniond& q) : q_(q.normalized()) {}

SO3 SO3::FromMatrix(const Eigen::Matrix3d& R) { return SO3(Eigen::Quaterniond(R)); }

SO3 SO3::Renormalized() const {
  // q <- q * (3 - |q|^2) / 2 : one Newton step towards |q| = 1 (exact to second order).
  const double n2 = q_.squaredNorm();
  Eigen::Quaterniond q = q_;
  q.coeffs() *= 0.5 * (3.0 - n2);
  return SO3(q, kNoNormalize);
}

SO3 SO3::Exp(const Tangent& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  double w, s;  // q = [cos(theta/2), sin(theta/2)/theta * phi]
  if (theta < kSmallAngle) {
    const double theta4 = theta2 * theta2;
    w = 1.0 - theta2 / 8.0 + theta4 / 384.0;
    s = 0.5 - theta2 / 48.0 + theta4 / 3840.0;
  } else {
    w = std::cos(0.5 * theta);
    s = std::sin(0.5 * theta) / theta;
  }
  Eigen::Quaterniond q(w, s * phi.x(), s * phi.y(), s * phi.z());
  return SO3(q);
}

SO3::Tangent SO3::Log() const {
  // Use the representative with w >= 0 so that the angle lies in [0, pi].
  Eigen::Vector4d c = q_.coeffs();  // x, y, z, w
  if (c.w() < 0) c = -c;
  const Eigen::Vector3d v = c.head<3>();
  const double n = v.norm();
  const double w = c.w();
  double scale;  // phi = scale * v
  if (n < 1e-8) {
    // theta = 2 atan(n/w) ~= 2 n / w (1 - n^2 / (3 w^2)).
    scale = 2.0 / w * (1.0 - n * n / (3.0 * w * w));
  } else {
    scale = 2.0 * std::atan2(n, w) / n;
  }
  return scale * v;
}

Eigen::Matrix3d SO3::Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d M;
  M << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return M;
}

Eigen::Vector3d SO3::Vee(const Eigen::Matrix3d& M) { return {M(2, 1), M(0, 2), M(1, 0)}; }

Eigen::Matrix3d SO3::RightJacobian(const Tangent& phi) {
  // Jr = I - (1 - cos t)/t^2 [phi]x + (t - sin t)/t^3 [phi]x^2   (Forster eq. 8)
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d W = Hat(phi);
  double a, b;
  if (theta < kSmallAngle) {
    a = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
    b = 1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0;
  } else {
    const double half_sin = std::sin(0.5 * theta);
    a = 2.0 * half_sin * half_sin / theta2;  // 1 - cos t = 2 sin^2(t/2), no cancellation
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Eigen::Matrix3d::Identity() - a * W + b * W * W;
}

Eigen::Matrix3d SO3::RightJacobianInverse(const Tangent& phi) {
  // Jr^-1 = I + 1/2 [phi]x + (1/t^2 - (1 + cos t)/(2 t sin t)) [phi]x^2   (Forster eq. 9)
  // with (1 + cos t)/sin t = cot(t/2), which stays finite at t = pi.
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d W = Hat(phi);
  double c;
  if (theta < kSmallAngle) {
    c = 1.0 / 12.0 + theta2 / 720.0 + theta2 * theta2 / 30240.0;
  } else {
    c = 1.0 / theta2 - 0.5 / (theta * std::tan(0.5 * theta));
  }
  return Eigen::Matrix3d::Identity() + 0.5 * W + c * W * W;
}

Eigen::Matrix3d SO3::LeftJacobian(const Tangent& phi) { return RightJacobian(-phi); }

Eigen::Matrix3d SO3::LeftJacobianInverse(const Tangent& phi) {
  return RightJacobianInverse(-phi);
}

}  // namespace dvio
