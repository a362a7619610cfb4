// Analytic trajectories with exact IMU measurements for the preintegration tests:
// body rate w_b = (R^T dR/dt)^vee from ZYX Euler angles and their derivatives, specific
// force a_b = R^T (d2p/dt2 - g), both exact at each sample time (no numerical differentiation).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/factors/imu_sample.h"

namespace dvio::testing {

struct ImuScenario {
  std::string name;
  // Position, velocity, acceleration in world.
  std::function<Eigen::Vector3d(double)> p, v, a;
  // Rotation and body angular rate.
  std::function<Eigen::Matrix3d(double)> R;
  std::function<Eigen::Vector3d(double)> w_body;

  NavState State(double t) const {
    NavState s;
    s.R_w_b = SO3::FromMatrix(R(t));
    s.p_w_b = p(t);
    s.v_w_b = v(t);
    return s;
  }
  // Exact samples every dt_s over [0, duration_s], with constant biases added.
  std::vector<ImuSample> Samples(double dt_s, double duration_s, const Eigen::Vector3d& g,
                                 const ImuBias& bias = ImuBias()) const {
    std::vector<ImuSample> out;
    const int64_t dt_ns = static_cast<int64_t>(std::llround(dt_s * 1e9));
    for (int64_t t_ns = 0; t_ns <= static_cast<int64_t>(duration_s * 1e9) + dt_ns; t_ns += dt_ns) {
      const double t = 1e-9 * static_cast<double>(t_ns);
      ImuSample s;
      s.t_ns = t_ns;
      s.gyro_rad_s = w_body(t) + bias.gyro;
      s.accel_m_s2 = R(t).transpose() * (a(t) - g) + bias.accel;
      out.push_back(s);
    }
    return out;
  }
};

// ZYX Euler angles (yaw, pitch, roll) and their rates -> R and body rate.
inline Eigen::Matrix3d EulerZYX(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}
inline Eigen::Vector3d EulerZYXBodyRate(double pitch, double roll, double yaw_dot, double pitch_dot,
                                        double roll_dot) {
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return Rx.transpose() * Ry.transpose() * Eigen::Vector3d(0, 0, yaw_dot) +
         Rx.transpose() * Eigen::Vector3d(0, pitch_dot, 0) + Eigen::Vector3d(roll_dot, 0, 0);
}

// Constant body rate and constant world acceleration.
inline ImuScenario ConstantRateScenario() {
  const Eigen::Vector3d w(0.3, -0.2, 0.5), p0(1, 2, 3), v0(0.5, -0.3, 0.2), a0(0.4, 0.1, -0.2);
  const Eigen::Matrix3d R0 = EulerZYX(0.3, -0.1, 0.2);
  ImuScenario s;
  s.name = "constant_rate";
  s.p = [=](double t) -> Eigen::Vector3d { return p0 + v0 * t + 0.5 * a0 * t * t; };
  s.v = [=](double t) -> Eigen::Vector3d { return v0 + a0 * t; };
  s.a = [=](double) -> Eigen::Vector3d { return a0; };
  s.R = [=](double t) -> Eigen::Matrix3d { return R0 * SO3::Exp(w * t).matrix(); };
  s.w_body = [=](double) -> Eigen::Vector3d { return w; };
  return s;
}

// Horizontal circle of radius 2 m at 1 rad/s, heading along the tangent.
inline ImuScenario CircleScenario() {
  const double r = 2.0, w = 1.0;
  ImuScenario s;
  s.name = "circle";
  s.p = [=](double t) -> Eigen::Vector3d { return {r * std::cos(w * t), r * std::sin(w * t), 1.0}; };
  s.v = [=](double t) -> Eigen::Vector3d { return {-r * w * std::sin(w * t), r * w * std::cos(w * t), 0.0}; };
  s.a = [=](double t) -> Eigen::Vector3d {
    return {-r * w * w * std::cos(w * t), -r * w * w * std::sin(w * t), 0.0};
  };
  s.R = [=](double t) -> Eigen::Matrix3d { return EulerZYX(w * t + M_PI / 2, 0.0, 0.0); };
  s.w_body = [=](double) -> Eigen::Vector3d { return {0.0, 0.0, w}; };
  return s;
}

// Figure-eight (Lissajous 1:2) with rolling, pitching and yawing body.
inline ImuScenario FigureEightScenario() {
  const double w = 0.8;
  ImuScenario s;
  s.name = "figure_eight";
  s.p = [=](double t) -> Eigen::Vector3d {
    return {2.0 * std::sin(w * t), 1.0 * std::sin(2 * w * t), 1.0 + 0.3 * std::sin(w * t)};
  };
  s.v = [=](double t) -> Eigen::Vector3d {
    return {2.0 * w * std::cos(w * t), 2.0 * w * std::cos(2 * w * t), 0.3 * w * std::cos(w * t)};
  };
  s.a = [=](double t) -> Eigen::Vector3d {
    return {-2.0 * w * w * std::sin(w * t), -4.0 * w * w * std::sin(2 * w * t), -0.3 * w * w * std::sin(w * t)};
  };
  // yaw = 0.4 t + 0.5 sin(0.5 t), pitch = 0.2 cos(0.7 t), roll = 0.3 sin(1.3 t)
  s.R = [=](double t) -> Eigen::Matrix3d {
    return EulerZYX(0.4 * t + 0.5 * std::sin(0.5 * t), 0.2 * std::cos(0.7 * t), 0.3 * std::sin(1.3 * t));
  };
  s.w_body = [=](double t) -> Eigen::Vector3d {
    return EulerZYXBodyRate(0.2 * std::cos(0.7 * t), 0.3 * std::sin(1.3 * t), 0.4 + 0.25 * std::cos(0.5 * t),
                            -0.14 * std::sin(0.7 * t), 0.39 * std::cos(1.3 * t));
  };
  return s;
}

}  // namespace dvio::testing
