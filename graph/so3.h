// SO(3): rotations as unit Hamilton quaternions (Eigen's order), with the exponential
// map, logarithm, adjoint and the right/left Jacobians of Exp and their inverses.
//
// Maths: Barfoot, "State Estimation for Robotics" (2017), sec. 7.1; Forster et al.,
// "On-Manifold Preintegration" (T-RO 2017), eq. 1-8 (Jr, Jr^-1). Every function is
// stable near zero (Taylor expansions) and near pi (Log via atan2, Jr^-1 via cot).
//
// Conventions (graph/conventions.h): right perturbation R <- R Exp(dtheta); the tangent
// of SO(3) is a rotation vector in radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dvio {

class SO3 {
 public:
  static constexpr int kDim = 3;
  using Tangent = Eigen::Vector3d;

  SO3() : q_(Eigen::Quaterniond::Identity()) {}
  // Normalizes q; q and -q give the same rotation.
  explicit SO3(const Eigen::Quaterniond& q);
  // Projects a (nearly) orthonormal matrix onto SO(3).
  static SO3 FromMatrix(const Eigen::Matrix3d& R);

  // Exp(phi): rotation by |phi| radians about phi/|phi|.
  static SO3 Exp(const Tangent& phi);
  // Log: rotation vector with angle in [0, pi].
  Tangent Log() const;

  static Eigen::Matrix3d Hat(const Eigen::Vector3d& v);
  static Eigen::Vector3d Vee(const Eigen::Matrix3d& M);

  // Right Jacobian: Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d).
  static Eigen::Matrix3d RightJacobian(const Tangent& phi);
  // Jr(phi)^-1: Log(Exp(phi) Exp(d)) ~= phi + Jr^-1(phi) d. Singular only at |phi| = 2 pi.
  static Eigen::Matrix3d RightJacobianInverse(const Tangent& phi);
  // Left Jacobian: Exp(phi + d) ~= Exp(Jl(phi) d) Exp(phi); Jl(phi) = Jr(-phi).
  static Eigen::Matrix3d LeftJacobian(const Tangent& phi);
  static Eigen::Matrix3d LeftJacobianInverse(const Tangent& phi);

  // Adjoint: R Exp(d) R^-1 = Exp(Adj() d). For SO(3) it is the rotation matrix.
  Eigen::Matrix3d Adj() const { return matrix(); }

  Eigen::Matrix3d matrix() const { return q_.toRotationMatrix(); }
  const Eigen::Quaterniond& quaternion() const { return q_; }

  SO3 inverse() const { return SO3(q_.conjugate(), kNoNormalize); }
  SO3 operator*(const SO3& other) const { return SO3(q_ * other.q_, kNoNormalize).Renormalized(); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q_ * p; }

  // Manifold operations used by the optimizer (right perturbation).
  SO3 Retract(const Tangent& delta) const { return *this * Exp(delta); }
  Tangent Local(const SO3& other) const { return (inverse() * other).Log(); }

 private:
  enum NoNormalize { kNoNormalize };
  SO3(const Eigen::Quaterniond& q, NoNormalize) : q_(q) {}
  // Cheap first-order renormalization that keeps products from drifting off the sphere.
  SO3 Renormalized() const;

  Eigen::Quaterniond q_;
};

}  // namespace dvio
