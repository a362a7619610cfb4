// SE(3) maths; see se3.h for the references.
#include "dvio/graph/se3.h"

#include <cmath>

namespace dvio {
namespace {

// Barfoot's Q(rho, phi) block of the SE(3) left Jacobian (Barfoot 2017, eq. 7.86), with
// Taylor coefficients below kSmall where the closed forms cancel.
Eigen::Matrix3d BarfootQ(const Eigen::Vector3d& phi, const Eigen::Vector3d& rho) {
  constexpr double kSmall = 5e-2;
  const double t2 = phi.squaredNorm();
  const double t = std::sqrt(t2);
  double c1, c2, c3;
  if (t < kSmall) {
    c1 = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
    c2 = -1.0 / 24.0 + t2 / 720.0 - t2 * t2 / 40320.0;
    c3 = -1.0 / 60.0 + t2 * (1.0 / 720.0 - 3.0 / 5040.0) + t2 * t2 * (-1.0 / 40320.0 + 3.0 / 362880.0);
  } else {
    const double s = std::sin(t), c = std::cos(t);
    c1 = (t - s) / (t2 * t);
    c2 = (1.0 - 0.5 * t2 - c) / (t2 * t2);
    c3 = c2 - 3.0 * (t - s - t2 * t / 6.0) / (t2 * t2 * t);
  }
  const Eigen::Matrix3d P = SO3::Hat(phi);
  const Eigen::Matrix3d R = SO3::Hat(rho);
  const Eigen::Matrix3d PR = P * R, RP = R * P, PRP = PR * P;
  return 0.5 * R + c1 * (PR + RP + PRP) - c2 * (P * PR + RP * P - 3.0 * PRP) -
         0.5 * c3 * (PRP * P + P * PRP);
}

}  // namespace

SE3 SE3::FromMatrix(const Eigen::Matrix4d& T) {
  return SE3(SO3::FromMatrix(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rotation_.matrix();
  T.topRightCorner<3, 1>() = translation_;
  return T;
}

SE3 SE3::inverse() const {
  const SO3 R_inv = rotation_.inverse();
  return SE3(R_inv, -(R_inv * translation_));
}

SE3 SE3::operator*(const SE3& other) const {
  return SE3(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

SE3 SE3::Exp(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  return SE3(SO3::Exp(omega), SO3::LeftJacobian(omega) * xi.tail<3>());
}

SE3::Tangent SE3::Log() const {
  Tangent xi;
  const Eigen::Vector3d omega = rotation_.Log();
  xi.head<3>() = omega;
  xi.tail<3>() = SO3::LeftJacobianInverse(omega) * translation_;
  return xi;
}

Eigen::Matrix4d SE3::Hat4(const Tangent& xi) {
  Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
  X.topLeftCorner<3, 3>() = SO3::Hat(xi.head<3>());
  X.topRightCorner<3, 1>() = xi.tail<3>();
  return X;
}

SE3::Tangent SE3::Vee4(const Eigen::Matrix4d& X) {
  Tangent xi;
  xi.head<3>() = SO3::Vee(X.topLeftCorner<3, 3>());
  xi.tail<3>() = X.topRightCorner<3, 1>();
  return xi;
}

SE3::Matrix6 SE3::Adj() const {
  Matrix6 A = Matrix6::Zero();
  const Eigen::Matrix3d R = rotation_.matrix();
  A.topLeftCorner<3, 3>() = R;
  A.bottomRightCorner<3, 3>() = R;
  A.bottomLeftCorner<3, 3>() = SO3::Hat(translation_) * R;
  return A;
}

SE3::Matrix6 SE3::LeftJacobian(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Matrix3d J = SO3::LeftJacobian(omega);
  Matrix6 Jl = Matrix6::Zero();
  Jl.topLeftCorner<3, 3>() = J;
  Jl.bottomRightCorner<3, 3>() = J;
  Jl.bottomLeftCorner<3, 3>() = BarfootQ(omega, xi.tail<3>());
  return Jl;
}

SE3::Matrix6 SE3::LeftJacobianInverse(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Matrix3d J_inv = SO3::LeftJacobianInverse(omega);
  Matrix6 Jl_inv = Matrix6::Zero();
  Jl_inv.topLeftCorner<3, 3>() = J_inv;
  Jl_inv.bottomRightCorner<3, 3>() = J_inv;
  Jl_inv.bottomLeftCorner<3, 3>() = -J_inv * BarfootQ(omega, xi.tail<3>()) * J_inv;
  return Jl_inv;
}

SE3 SE3::Retract(const Tangent& delta) const {
  return SE3(rotation_ * SO3::Exp(delta.head<3>()), translation_ + rotation_ * delta.tail<3>());
}

SE3::Tangent SE3::Local(const SE3& other) const {
  Tangent d;
  const SO3 R_inv = rotation_.inverse();
  d.head<3>() = (R_inv * other.rotation_).Log();
  d.tail<3>() = R_inv * (other.translation_ - translation_);
  return d;
}

}  // namespace dvio
