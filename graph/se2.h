// SE(2): planar rigid transforms T_a_b = (theta_a_b, p_a_b), tangent order [theta, x, y].
//
// Group exponential Exp([w, v]) = (w, V(w) v), V(w) = sin(w)/w I + (1 - cos(w))/w J with
// J the 90-degree rotation (Barfoot 2017, sec. 7.1; Eade, "Lie Groups for 2D and 3D
// Transformations", sec. 3). Left Jacobian [[1, 0], [q, V]] with
// q = (V'(w) - J V(w)) v, derived from Exp(xi + d) ~= Exp(Jl d) Exp(xi).
// Optimizer retraction as in SE(3): theta <- theta + dtheta, p <- p + R dp.
#pragma once

#include <Eigen/Core>

namespace dvio {

class SE2 {
 public:
  static constexpr int kDim = 3;
  using Tangent = Eigen::Vector3d;
  using Matrix3 = Eigen::Matrix3d;

  SE2() : theta_(0.0), translation_(Eigen::Vector2d::Zero()) {}
  // theta is wrapped to (-pi, pi].
  SE2(double theta, const Eigen::Vector2d& translation);

  double theta() const { return theta_; }
  const Eigen::Vector2d& translation() const { return translation_; }
  Eigen::Matrix2d rotation_matrix() const;
  Eigen::Matrix3d matrix() const;

  SE2 inverse() const;
  SE2 operator*(const SE2& other) const;
  Eigen::Vector2d operator*(const Eigen::Vector2d& p_b) const {
    return rotation_matrix() * p_b + translation_;
  }

  static SE2 Exp(const Tangent& xi);
  Tangent Log() const;
  static Eigen::Matrix3d Hat(const Tangent& xi);
  static Tangent Vee(const Eigen::Matrix3d& X);

  // T Exp(xi) T^-1 = Exp(Adj() xi), Adj = [[1, 0], [(y, -x)^T, R]].
  Matrix3 Adj() const;
  static Matrix3 LeftJacobian(const Tangent& xi);
  static Matrix3 LeftJacobianInverse(const Tangent& xi);
  static Matrix3 RightJacobian(const Tangent& xi) { return LeftJacobian(-xi); }
  static Matrix3 RightJacobianInverse(const Tangent& xi) { return LeftJacobianInverse(-xi); }

  SE2 Retract(const Tangent& delta) const;
  Tangent Local(const SE2& other) const;

  // Wraps an angle to (-pi, pi].
  static double WrapAngle(double angle);

 private:
  double theta_;
  Eigen::Vector2d translation_;
};

}  // namespace dvio
