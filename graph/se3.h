// SE(3): rigid transforms T_a_b = (R_a_b, p_a_b), p_a = R_a_b p_b + p_a_b.
//
// Two different "tangent" notions live here, both with the order [rotation, translation]:
//  * the group exponential Exp/Log with twist xi = [omega, v] (Barfoot 2017, sec. 7.1.3;
//    left/right Jacobians with Barfoot's Q block, eq. 7.86), used for interpolation and
//    B-splines;
//  * the optimizer's retraction (graph/conventions.h): R <- R Exp(dtheta), p <- p + R dp.
//    It is the product retraction of SO(3) x R^3 expressed in the body frame, which keeps
//    IMU and relative-pose Jacobians simple (Forster et al. 2017, sec. III-C).
#pragma once

#include <Eigen/Core>

#include "dvio/graph/so3.h"

namespace dvio {

class SE3 {
 public:
  static constexpr int kDim = 6;
  using Tangent = Eigen::Matrix<double, 6, 1>;
  using Matrix6 = Eigen::Matrix<double, 6, 6>;

  SE3() : translation_(Eigen::Vector3d::Zero()) {}
  SE3(const SO3& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation), translation_(translation) {}
  SE3(const Eigen::Quaterniond& q, const Eigen::Vector3d& translation)
      : rotation_(q), translation_(translation) {}
  // From a 4x4 homogeneous matrix (rotation block projected onto SO(3)).
  static SE3 FromMatrix(const Eigen::Matrix4d& T);

  const SO3& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  Eigen::Matrix4d matrix() const;

  SE3 inverse() const;
  SE3 operator*(const SE3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_b) const {
    return rotation_ * p_b + translation_;
  }

  // Group exponential of xi = [omega, v]: (Exp(omega), Jl(omega) v).
  static SE3 Exp(const Tangent& xi);
  Tangent Log() const;
  static Eigen::Matrix4d Hat4(const Tangent& xi);
  static Tangent Vee4(const Eigen::Matrix4d& X);

  // Adjoint: T Exp(xi) T^-1 = Exp(Adj() xi), Adj = [[R, 0], [p^ R, R]].
  Matrix6 Adj() const;
  // Jacobians of the group exponential: Exp(xi + d) ~= Exp(xi) Exp(Jr d) ~= Exp(Jl d) Exp(xi).
  static Matrix6 LeftJacobian(const Tangent& xi);
  static Matrix6 LeftJacobianInverse(const Tangent& xi);
  static Matrix6 RightJacobian(const Tangent& xi) { return LeftJacobian(-xi); }
  static Matrix6 RightJacobianInverse(const Tangent& xi) { return LeftJacobianInverse(-xi); }

  // Optimizer retraction and its inverse (graph/conventions.h).
  SE3 Retract(const Tangent& delta) const;
  Tangent Local(const SE3& other) const;

 private:
  SO3 rotation_;
  Eigen::Vector3d translation_;
};

}  // namespace dvio
