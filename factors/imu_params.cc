// ImuParams checks (see imu_params.h; Forster et al. T-RO 2017 sec. IV-A).
#include "dvio/factors/imu_params.h"

#include <cmath>
#include <stdexcept>


namespace dvio {

const char* ImuIntegrationSchemeName(ImuIntegrationScheme scheme) {
  return scheme == ImuIntegrationScheme::kEuler ? "euler" : "midpoint";
}

ImuIntegrationScheme ParseImuIntegrationScheme(const std::string& name) {
  if (name == "euler") return ImuIntegrationScheme::kEuler;
  if (name == "midpoint") return ImuIntegrationScheme::kMidpoint;
  throw std::invalid_argument("unknown IMU integration scheme '" + name +
                              "' (expected euler or midpoint)");
}

double ImuParams::GyroSigma(double dt) const {
  return gyro_noise_density * gyro_noise_inflation / std::sqrt(dt);
}
double ImuParams::AccelSigma(double dt) const {
  return accel_noise_density * accel_noise_inflation / std::sqrt(dt);
}

void ImuParams::Validate() const {
  auto positive = [](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0.0)) {
      throw std::invalid_argument(std::string("ImuParams.") + name + " must be finite and > 0, got " +
                                  std::to_string(v));
    }
  };
  auto non_negative = [](double v, const char* name) {
    if (!(std::isfinite(v) && v >= 0.0)) {
      throw std::invalid_argument(std::string("ImuParams.") + name + " must be finite and >= 0, got " +
                                  std::to_string(v));
    }
  };
  positive(gyro_noise_density, "gyro_noise_density");
  positive(accel_noise_density, "accel_noise_density");
  positive(gyro_random_walk, "gyro_random_walk");
  positive(accel_random_walk, "accel_random_walk");
  non_negative(rate_hz, "rate_hz");
  positive(gyro_noise_inflation, "gyro_noise_inflation");
  positive(accel_noise_inflation, "accel_noise_inflation");
  positive(random_walk_inflation, "random_walk_inflation");
  non_negative(integration_noise_density, "integration_noise_density");
  non_negative(reintegrate_gyro_bias_threshold, "reintegrate_gyro_bias_threshold");
  non_negative(reintegrate_accel_bias_threshold, "reintegrate_accel_bias_threshold");
  if (max_sample_gap_ns < 0) throw std::invalid_argument("ImuParams.max_sample_gap_ns must be >= 0");
  if (!gravity_w.allFinite()) throw std::invalid_argument("ImuParams.gravity_w must be finite");
}

}  // namespace dvio
