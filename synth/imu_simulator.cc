// Analytic IMU with the Kalibr noise model: see imu_simulator.h.
#include "dvio/synth/imu_simulator.h"

#include <cmath>
#include <stdexcept>

#include "dvio/synth/random.h"

namespace dvio::synth {
namespace {
// Random streams (one per noise source and axis).
constexpr uint64_t kStreamGyroWhite = 0x100;
constexpr uint64_t kStreamAccelWhite = 0x200;
constexpr uint64_t kStreamGyroWalk = 0x300;
constexpr uint64_t kStreamAccelWalk = 0x400;

Eigen::Vector3d Normal3(uint64_t seed, uint64_t stream, uint64_t k) {
  return Eigen::Vector3d(Gaussian(seed, stream + 0, k), Gaussian(seed, stream + 1, k),
                         Gaussian(seed, stream + 2, k));
}
}  // namespace

void IdealImu(const KinematicState& state, double gravity_m_s2, Eigen::Vector3d* gyro_rad_s,
              Eigen::Vector3d* accel_m_s2) {
  const Eigen::Vector3d g_w(0.0, 0.0, -gravity_m_s2);
  *gyro_rad_s = state.omega_b;
  *accel_m_s2 = state.T_w_b.rotation().inverse() * (state.a_w - g_w);
}

std::vector<SimulatedImuSample> SimulateImu(const SplineTrajectory& trajectory,
                                            const ImuSimOptions& options) {
  if (!(options.rate_hz > 0.0)) throw std::invalid_argument("imu rate_hz must be > 0");
  const int64_t step_ns = static_cast<int64_t>(std::llround(1e9 / options.rate_hz));
  const double dt = step_ns * 1e-9;
  std::vector<SimulatedImuSample> samples;
  Eigen::Vector3d b_g = options.noise ? options.initial_gyro_bias : Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = options.noise ? options.initial_accel_bias : Eigen::Vector3d::Zero();
  const double sigma_g = options.gyro_noise_density / std::sqrt(dt);
  const double sigma_a = options.accel_noise_density / std::sqrt(dt);
  const double sigma_bg = options.gyro_random_walk * std::sqrt(dt);
  const double sigma_ba = options.accel_random_walk * std::sqrt(dt);
  uint64_t k = 0;
  for (int64_t t = trajectory.begin_ns(); t <= trajectory.end_ns(); t += step_ns, ++k) {
    SimulatedImuSample sample;
    sample.t_ns = t;
    IdealImu(trajectory.Evaluate(t), options.gravity_m_s2, &sample.gyro_rad_s, &sample.accel_m_s2);
    sample.gyro_bias = b_g;
    sample.accel_bias = b_a;
    if (options.noise) {
      sample.gyro_rad_s += b_g + sigma_g * Normal3(options.seed, kStreamGyroWhite, k);
      sample.accel_m_s2 += b_a + sigma_a * Normal3(options.seed, kStreamAccelWhite, k);
      b_g += sigma_bg * Normal3(options.seed, kStreamGyroWalk, k);
      b_a += sigma_ba * Normal3(options.seed, kStreamAccelWalk, k);
    }
    samples.push_back(sample);
  }
  return samples;
}

}  // namespace dvio::synth
