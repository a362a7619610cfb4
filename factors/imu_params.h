// ImuParams: every tunable of IMU preintegration (noise model, gravity, integration
// scheme, covariance inflation, re-integration threshold, input validation). Its loaders
// (EuRoC imu0/sensor.yaml, Kalibr imu.yaml, dvio's own options YAML) are in io/imu_params_io.h.
//
// Noise model: Forster et al., "On-Manifold Preintegration for Real-Time Visual-Inertial
// Odometry" (T-RO 2017), sec. IV-A and eq. 62-63: continuous-time white-noise densities
// (sigma_c) and bias random-walk densities. The discrete-time sigma of one sample over an
// interval dt is sigma_c / sqrt(dt) (= density * sqrt(rate) at the nominal rate), the
// Kalibr/EuRoC convention; a bias random walk over an interval dt has sigma_rw * sqrt(dt).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "dvio/config/options.h"

namespace dvio {

enum class ImuIntegrationScheme {
  // Sample k held constant over [t_k, t_k+1) (Forster eq. 37-38; GTSAM's convention).
  kEuler,
  // Gyro averaged over the interval, accelerometer averaged in the rotated frame (the
  // trapezoid rule on the rotated specific force; VINS-Mono's midpoint integration).
  kMidpoint,
};
const char* ImuIntegrationSchemeName(ImuIntegrationScheme scheme);
// "euler" / "midpoint"; throws std::invalid_argument otherwise.
ImuIntegrationScheme ParseImuIntegrationScheme(const std::string& name);

struct ImuParams {
  // Continuous-time noise densities (EuRoC ADIS16448 defaults from imu0/sensor.yaml).
  double gyro_noise_density = 1.6968e-04;  // [rad/s/sqrt(Hz)]
  double accel_noise_density = 2.0e-3;     // [m/s^2/sqrt(Hz)]
  double gyro_random_walk = 1.9393e-05;    // [rad/s^2/sqrt(Hz)]
  double accel_random_walk = 3.0e-3;       // [m/s^3/sqrt(Hz)]
  double rate_hz = 200.0;                  // nominal sample rate [Hz] (informational)

  // Gravity in the world frame [m/s^2] (EuRoC world: z up).
  Eigen::Vector3d gravity_w = Eigen::Vector3d(0.0, 0.0, -9.81);

  ImuIntegrationScheme scheme = ImuIntegrationScheme::kMidpoint;

  // Covariance inflation (documented, all default 1 = the datasheet model as is):
  // the white-noise densities are multiplied by these factors before propagation (so the
  // preintegrated covariance scales with their square), the random walks likewise in
  // BiasRandomWalkFactor. Real EuRoC data needs > 1 for consistency: with the datasheet
  // values the mean NEES of 1 s windows against ground truth is ~870-1100 (expected 9);
  // gyro and accel inflation 10 brings it to 8.7 (V1_01, vicon2gt) and 11 (V1_02), but
  // then short windows are over-conservative (NEES 0.5-5 at 0.05 s): the real error is
  // not white noise (`dvio imu --tables`, benchmarks/harness/imu_consistency.h). VINS-Mono and OKVIS
  // also ship densities ~5-20x the datasheet.
  double gyro_noise_inflation = 1.0;    // [-]
  double accel_noise_inflation = 1.0;   // [-]
  double random_walk_inflation = 1.0;   // [-]
  // Extra white noise on the position integration (GTSAM's integrationCovariance),
  // [m/s^2/sqrt(Hz)]-like density added to the dp block as sigma^2 * dt per step. 0 = none.
  double integration_noise_density = 0.0;

  // Re-integration: when the bias estimate moves away from the linearization point by
  // more than these (max abs component), ImuPreintegration::MaybeReintegrate integrates
  // again from the stored samples instead of relying on the first-order correction.
  double reintegrate_gyro_bias_threshold = 1e-3;   // [rad/s]
  double reintegrate_accel_bias_threshold = 5e-2;  // [m/s^2]

  // Input validation: a gap between consecutive samples longer than this is an error
  // (std::invalid_argument naming both timestamps). 0 = no limit.
  int64_t max_sample_gap_ns = 50'000'000;  // [ns] (10 samples at 200 Hz)

  // Discrete sigmas for an interval dt [s] (inflation applied).
  double GyroSigma(double dt) const;    // [rad/s]
  double AccelSigma(double dt) const;   // [m/s^2]
  // Checks every field (positive densities, finite gravity ...); throws
  // std::invalid_argument naming the field.
  void Validate() const;
  // Loading and saving (EuRoC sensor.yaml, Kalibr imu.yaml, dvio's options YAML) are in
  // io/imu_params_io.h, with the other readers.

  // The field list (config/options.h) behind LoadImuParams / ImuParamsToYaml, the backend's
  // `imu:` section and the Python properties.
  template <typename V>
  void VisitFields(V& v) {
    v("gyro_noise_density", gyro_noise_density, "rad/s/sqrt(Hz)", "gyro white noise", opt::Above(0));
    v("accel_noise_density", accel_noise_density, "m/s^2/sqrt(Hz)", "accelerometer white noise", opt::Above(0));
    v("gyro_random_walk", gyro_random_walk, "rad/s^2/sqrt(Hz)", "gyro bias random walk", opt::Above(0));
    v("accel_random_walk", accel_random_walk, "m/s^3/sqrt(Hz)", "accelerometer bias random walk", opt::Above(0));
    v("rate_hz", rate_hz, "Hz", "nominal sample rate (informational)", opt::Min(0));
    v("gravity_w", gravity_w, "m/s^2", "gravity in the world frame");
    v("scheme", scheme, "", "integration scheme",
      opt::Names<ImuIntegrationScheme>{{{"euler", ImuIntegrationScheme::kEuler},
                                        {"midpoint", ImuIntegrationScheme::kMidpoint}}});
    v("gyro_noise_inflation", gyro_noise_inflation, "-", "gyro white-noise factor", opt::Above(0));
    v("accel_noise_inflation", accel_noise_inflation, "-", "accelerometer white-noise factor", opt::Above(0));
    v("random_walk_inflation", random_walk_inflation, "-", "random-walk factor", opt::Above(0));
    v("integration_noise_density", integration_noise_density, "m/s/sqrt(Hz)", "extra position noise, 0: none",
      opt::Min(0));
    v("reintegrate_gyro_bias_threshold", reintegrate_gyro_bias_threshold, "rad/s",
      "re-integrate when the gyro bias moves more", opt::Min(0));
    v("reintegrate_accel_bias_threshold", reintegrate_accel_bias_threshold, "m/s^2",
      "re-integrate when the accelerometer bias moves more", opt::Min(0));
    v("max_sample_gap_ns", max_sample_gap_ns, "ns", "longer gaps between samples are an error, 0: no limit",
      opt::Min(0));
  }
};
// Cross-field checks (config/options.h): Validate().
inline void ValidateOptions(const ImuParams& p) { p.Validate(); }

}  // namespace dvio
