// The variable types a factor graph can hold, and the traits the engine uses to move
// along each manifold with the optimizer's retraction (graph/conventions.h).
//
//   type             tangent dim   retraction
//   SE3  (Pose)           6        R <- R Exp(dtheta), p <- p + R dp
//   SE2  (Pose2)          3        theta <- theta + dtheta, p <- p + R dp
//   Eigen::Vector3d       3        v <- v + dv            (Velocity, Point3)
//   ImuBias               6        [b_g; b_a] <- [b_g; b_a] + db   (gyro first)
//   Eigen::VectorXd       n        x <- x + dx            (VectorN, any size)
//
// A factor names the types it acts on (factor.h); a mismatch between a factor and the
// value stored under a key is reported with both type names and the key.
#pragma once

#include <Eigen/Core>
#include <string>
#include <variant>

#include "dvio/graph/se2.h"
#include "dvio/graph/se3.h"

namespace dvio {

using Pose = SE3;
using Pose2 = SE2;
using Velocity = Eigen::Vector3d;

// IMU biases: gyroscope [rad/s] and accelerometer [m/s^2]. Tangent order [gyro, accel].
struct ImuBias {
  static constexpr int kDim = 6;
  using Tangent = Eigen::Matrix<double, 6, 1>;

  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();

  ImuBias() = default;
  ImuBias(const Eigen::Vector3d& gyro_rad_s, const Eigen::Vector3d& accel_m_s2)
      : gyro(gyro_rad_s), accel(accel_m_s2) {}
  Tangent vector() const {
    Tangent t;
    t << gyro, accel;
    return t;
  }
  static ImuBias FromVector(const Tangent& t) { return ImuBias(t.head<3>(), t.tail<3>()); }
  ImuBias Retract(const Tangent& d) const { return FromVector(vector() + d); }
  Tangent Local(const ImuBias& other) const { return other.vector() - vector(); }
};

// A fixed-size vector variable, stored as Eigen::VectorXd (so any size fits one Values),
// seen by a factor as Eigen::Matrix<double, N, 1>. Use `VectorN<4>` in a factor's type list.
template <int N>
struct VectorN {};

// What one key holds.
using Variable = std::variant<SE3, SE2, Eigen::Vector3d, ImuBias, Eigen::VectorXd>;

// Runtime operations on a Variable (used by the engine, the solvers and the checker).
int TangentDim(const Variable& v);
// v retracted by delta[0 .. TangentDim(v)).
Variable Retract(const Variable& v, const double* delta);
// Local coordinates of `to` around `from` (the inverse of Retract).
Eigen::VectorXd Local(const Variable& from, const Variable& to);
// The same into out[0 .. TangentDim(from)) (no allocation).
void Local(const Variable& from, const Variable& to, double* out);
std::string TypeName(const Variable& v);

// Compile-time traits: how a factor's declared type maps onto the stored Variable.
template <typename T>
struct VariableTraits {
  using Value = T;    // what the factor sees
  using Stored = T;   // what Values stores
  static constexpr int kDim = T::kDim;
  static const char* Name();
};
template <>
struct VariableTraits<Eigen::Vector3d> {
  using Value = Eigen::Vector3d;
  using Stored = Eigen::Vector3d;
  static constexpr int kDim = 3;
  static const char* Name() { return "Vector3"; }
};
template <int N>
struct VariableTraits<VectorN<N>> {
  using Value = Eigen::Matrix<double, N, 1>;
  using Stored = Eigen::VectorXd;
  static constexpr int kDim = N;
  static const char* Name() { return "VectorN"; }
};
template <>
inline const char* VariableTraits<SE3>::Name() { return "SE3"; }
template <>
inline const char* VariableTraits<SE2>::Name() { return "SE2"; }
template <>
inline const char* VariableTraits<ImuBias>::Name() { return "ImuBias"; }

}  // namespace dvio
