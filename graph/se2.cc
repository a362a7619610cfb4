// SE(2) maths; see se2.h for the references.
#include "dvio/graph/se2.h"

#include <cmath>
#include <numbers>

#include <Eigen/LU>

namespace dvio {
namespace {

constexpr double kSmall = 1e-2;

const Eigen::Matrix2d kJ = (Eigen::Matrix2d() << 0, -1, 1, 0).finished();

// V(w) = a I + b J with a = sin(w)/w, b = (1 - cos(w))/w, and their derivatives.
struct VCoefficients {
  double a, b, da, db;
};

VCoefficients ComputeV(double w) {
  VCoefficients c;
  const double w2 = w * w;
  if (std::abs(w) < kSmall) {
    c.a = 1.0 - w2 / 6.0 + w2 * w2 / 120.0;
    c.b = w / 2.0 - w * w2 / 24.0 + w * w2 * w2 / 720.0;
    c.da = -w / 3.0 + w * w2 / 30.0;
    c.db = 0.5 - w2 / 8.0 + w2 * w2 / 144.0;
  } else {
    const double s = std::sin(w), co = std::cos(w);
    c.a = s / w;
    c.b = (1.0 - co) / w;
    c.da = (w * co - s) / w2;
    c.db = (w * s - (1.0 - co)) / w2;
  }
  return c;
}

}  // namespace

double SE2::WrapAngle(double angle) {
  constexpr double kPi = std::numbers::pi;
  double a = std::fmod(angle + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

SE2::SE2(double theta, const Eigen::Vector2d& translation)
    : theta_(WrapAngle(theta)), translation_(translation) {}

Eigen::Matrix2d SE2::rotation_matrix() const {
  const double c = std::cos(theta_), s = std::sin(theta_);
  return (Eigen::Matrix2d() << c, -s, s, c).finished();
}

Eigen::Matrix3d SE2::matrix() const {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T.topLeftCorner<2, 2>() = rotation_matrix();
  T.topRightCorner<2, 1>() = translation_;
  return T;
}

SE2 SE2::inverse() const {
  return SE2(-theta_, -(rotation_matrix().transpose() * translation_));
}

SE2 SE2::operator*(const SE2& other) const {
  return SE2(theta_ + other.theta_, rotation_matrix() * other.translation_ + translation_);
}

SE2 SE2::Exp(const Tangent& xi) {
  const VCoefficients c = ComputeV(xi(0));
  const Eigen::Vector2d v = xi.tail<2>();
  return SE2(xi(0), c.a * v + c.b * (kJ * v));
}

SE2::Tangent SE2::Log() const {
  const VCoefficients c = ComputeV(theta_);
  // V^-1 = (a I - b J) / (a^2 + b^2) since J^2 = -I.
  const double det = c.a * c.a + c.b * c.b;
  const Eigen::Vector2d v = (c.a * translation_ - c.b * (kJ * translation_)) / det;
  return Tangent(theta_, v.x(), v.y());
}

Eigen::Matrix3d SE2::Hat(const Tangent& xi) {
  Eigen::Matrix3d X = Eigen::Matrix3d::Zero();
  X(0, 1) = -xi(0);
  X(1, 0) = xi(0);
  X(0, 2) = xi(1);
  X(1, 2) = xi(2);
  return X;
}

SE2::Tangent SE2::Vee(const Eigen::Matrix3d& X) { return Tangent(X(1, 0), X(0, 2), X(1, 2)); }

SE2::Matrix3 SE2::Adj() const {
  Matrix3 A = Matrix3::Zero();
  A(0, 0) = 1.0;
  A(1, 0) = translation_.y();
  A(2, 0) = -translation_.x();
  A.bottomRightCorner<2, 2>() = rotation_matrix();
  return A;
}

SE2::Matrix3 SE2::LeftJacobian(const Tangent& xi) {
  const VCoefficients c = ComputeV(xi(0));
  const Eigen::Vector2d v = xi.tail<2>();
  Matrix3 Jl = Matrix3::Zero();
  Jl(0, 0) = 1.0;
  // q = (V' - J V) v = (a' + b) v + (b' - a) J v.
  Jl.block<2, 1>(1, 0) = (c.da + c.b) * v + (c.db - c.a) * (kJ * v);
  Jl.bottomRightCorner<2, 2>() = c.a * Eigen::Matrix2d::Identity() + c.b * kJ;
  return Jl;
}

SE2::Matrix3 SE2::LeftJacobianInverse(const Tangent& xi) {
  const Matrix3 Jl = LeftJacobian(xi);
  const Eigen::Matrix2d V = Jl.bottomRightCorner<2, 2>();
  const double det = V.determinant();
  Eigen::Matrix2d V_inv;
  V_inv << V(1, 1), -V(0, 1), -V(1, 0), V(0, 0);
  V_inv /= det;
  Matrix3 inv = Matrix3::Zero();
  inv(0, 0) = 1.0;
  inv.block<2, 1>(1, 0) = -V_inv * Jl.block<2, 1>(1, 0);
  inv.bottomRightCorner<2, 2>() = V_inv;
  return inv;
}

SE2 SE2::Retract(const Tangent& delta) const {
  return SE2(theta_ + delta(0), translation_ + rotation_matrix() * delta.tail<2>());
}

SE2::Tangent SE2::Local(const SE2& other) const {
  const Eigen::Vector2d dp = rotation_matrix().transpose() * (other.translation_ - translation_);
  return Tangent(WrapAngle(other.theta_ - theta_), dp.x(), dp.y());
}

}  // namespace dvio
