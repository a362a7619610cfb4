// IMU measurements from a continuous trajectory's analytic derivatives, with the
// continuous-time noise model of Kalibr / EuRoC sensor.yaml (Furgale et al., IROS 2013;
// Kalibr wiki "IMU Noise Model"):
//   gyro  = omega_b + b_g + n_g,                       n_g ~ N(0, sigma_g^2 / dt)
//   accel = R_w_b^T (a_w - g_w) + b_a + n_a,           n_a ~ N(0, sigma_a^2 / dt)
//   b_{k+1} = b_k + sigma_b sqrt(dt) w_k               (bias random walk)
// with sigma_* the sensor.yaml densities and g_w = (0, 0, -gravity).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/synth/trajectory.h"

namespace dvio::synth {

struct ImuSimOptions {
  double rate_hz = 200.0;  // sample rate [Hz] (EuRoC: 200)
  double gravity_m_s2 = 9.81;  // |g|, along -z of the world [m/s^2]
  // false: exact measurements (no white noise, no bias random walk, zero biases).
  bool noise = true;
  // EuRoC imu0/sensor.yaml (ADIS16448) values.
  double gyro_noise_density = 1.6968e-04;   // [rad/s/sqrt(Hz)]
  double gyro_random_walk = 1.9393e-05;     // [rad/s^2/sqrt(Hz)]
  double accel_noise_density = 2.0e-3;      // [m/s^2/sqrt(Hz)]
  double accel_random_walk = 3.0e-3;        // [m/s^3/sqrt(Hz)]
  // Biases at the first sample when noise is on; EuRoC V1_01-like magnitudes
  // (vicon2gt estimate, rounded) [rad/s], [m/s^2].
  Eigen::Vector3d initial_gyro_bias = Eigen::Vector3d(-0.002, 0.021, 0.077);
  Eigen::Vector3d initial_accel_bias = Eigen::Vector3d(-0.013, 0.103, 0.093);
  uint64_t seed = 1;

  template <typename V>
  void VisitFields(V& v) {
    v("rate_hz", rate_hz, "Hz", "sample rate", opt::Above(0));
    v("gravity_m_s2", gravity_m_s2, "m/s^2", "|g|, along -z of the world", opt::Above(0));
    v.Skip(noise);  // the sequence's noise
    v("gyro_noise_density", gyro_noise_density, "rad/s/sqrt(Hz)", "", opt::Min(0));
    v("gyro_random_walk", gyro_random_walk, "rad/s^2/sqrt(Hz)", "", opt::Min(0));
    v("accel_noise_density", accel_noise_density, "m/s^2/sqrt(Hz)", "", opt::Min(0));
    v("accel_random_walk", accel_random_walk, "m/s^3/sqrt(Hz)", "", opt::Min(0));
    v("initial_gyro_bias", initial_gyro_bias, "rad/s", "gyro bias at the first sample (noise on)");
    v("initial_accel_bias", initial_accel_bias, "m/s^2", "accelerometer bias at the first sample (noise on)");
    v.Skip(seed);  // the sequence's seed
  }
};

struct SimulatedImuSample {
  int64_t t_ns = 0;
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();   // true bias in this sample
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
};

// Noise-free, bias-free measurement at a trajectory state.
void IdealImu(const KinematicState& state, double gravity_m_s2, Eigen::Vector3d* gyro_rad_s,
              Eigen::Vector3d* accel_m_s2);

// Samples at begin_ns + k / rate_hz for k = 0.. while <= end_ns.
std::vector<SimulatedImuSample> SimulateImu(const SplineTrajectory& trajectory,
                                            const ImuSimOptions& options);

}  // namespace dvio::synth
