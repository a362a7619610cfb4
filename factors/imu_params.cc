// ImuParams loaders and checks (see imu_params.h; Forster et al. T-RO 2017 sec. IV-A).
#include "factors/imu_params.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "io/calibration.h"
#include "io/text_parsing.h"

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

ImuParams ImuParams::FromNoise(const ImuNoise& noise) {
  ImuParams p;
  p.gyro_noise_density = noise.gyro_noise_density;
  p.accel_noise_density = noise.accel_noise_density;
  p.gyro_random_walk = noise.gyro_random_walk;
  p.accel_random_walk = noise.accel_random_walk;
  if (noise.rate_hz > 0) p.rate_hz = noise.rate_hz;
  p.Validate();
  return p;
}

ImuParams ImuParams::FromEurocSensorYaml(const std::string& path) {
  const ImuNoise noise = LoadEurocImuNoise(path);
  try {
    return FromNoise(noise);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

ImuParams ImuParams::FromKalibrYaml(const std::string& path, const std::string& imu_name) {
  const YAML::Node root = LoadYamlFile(path);
  // Kalibr's imu.yaml nests the model under the IMU's name; accept a flat file too.
  YAML::Node node = root[imu_name] ? root[imu_name] : root;
  if (!node.IsMap()) throw ParseError(path, 0, "'" + imu_name + "' must be a map");
  ImuNoise noise;
  noise.accel_noise_density = YamlDouble(node, "accelerometer_noise_density", path);
  noise.accel_random_walk = YamlDouble(node, "accelerometer_random_walk", path);
  noise.gyro_noise_density = YamlDouble(node, "gyroscope_noise_density", path);
  noise.gyro_random_walk = YamlDouble(node, "gyroscope_random_walk", path);
  noise.rate_hz = node["update_rate"] ? YamlDouble(node, "update_rate", path) : 0.0;
  try {
    return FromNoise(noise);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

ImuParams ImuParams::FromOptionsYaml(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  ImuParams p;
  auto read = [&](const char* key, double* out) {
    if (root[key]) *out = YamlDouble(root, key, path);
  };
  read("gyro_noise_density", &p.gyro_noise_density);
  read("accel_noise_density", &p.accel_noise_density);
  read("gyro_random_walk", &p.gyro_random_walk);
  read("accel_random_walk", &p.accel_random_walk);
  read("rate_hz", &p.rate_hz);
  read("gyro_noise_inflation", &p.gyro_noise_inflation);
  read("accel_noise_inflation", &p.accel_noise_inflation);
  read("random_walk_inflation", &p.random_walk_inflation);
  read("integration_noise_density", &p.integration_noise_density);
  read("reintegrate_gyro_bias_threshold", &p.reintegrate_gyro_bias_threshold);
  read("reintegrate_accel_bias_threshold", &p.reintegrate_accel_bias_threshold);
  if (root["max_sample_gap_ns"]) {
    const double gap = YamlDouble(root, "max_sample_gap_ns", path);
    if (gap != std::floor(gap) || gap < 0) {
      throw ParseError(path, root["max_sample_gap_ns"].Mark().line + 1,
                       "'max_sample_gap_ns' must be a non-negative integer");
    }
    p.max_sample_gap_ns = static_cast<int64_t>(gap);
  }
  if (root["gravity_w"]) {
    const std::vector<double> g = YamlDoubles(root, "gravity_w", path, 3);
    p.gravity_w = Eigen::Vector3d(g[0], g[1], g[2]);
  }
  if (root["scheme"]) {
    const YAML::Node s = root["scheme"];
    try {
      p.scheme = ParseImuIntegrationScheme(s.as<std::string>());
    } catch (const std::exception& e) {
      throw ParseError(path, s.Mark().line + 1, std::string("'scheme': ") + e.what());
    }
  }
  try {
    p.Validate();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return p;
}

std::string ImuParams::ToYaml() const {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "# dvio ImuParams (factors/imu_params.h)\n"
      << "gyro_noise_density: " << gyro_noise_density << "  # [rad/s/sqrt(Hz)]\n"
      << "accel_noise_density: " << accel_noise_density << "  # [m/s^2/sqrt(Hz)]\n"
      << "gyro_random_walk: " << gyro_random_walk << "  # [rad/s^2/sqrt(Hz)]\n"
      << "accel_random_walk: " << accel_random_walk << "  # [m/s^3/sqrt(Hz)]\n"
      << "rate_hz: " << rate_hz << "  # [Hz]\n"
      << "gravity_w: [" << gravity_w.x() << ", " << gravity_w.y() << ", " << gravity_w.z()
      << "]  # [m/s^2]\n"
      << "scheme: " << ImuIntegrationSchemeName(scheme) << "\n"
      << "gyro_noise_inflation: " << gyro_noise_inflation << "\n"
      << "accel_noise_inflation: " << accel_noise_inflation << "\n"
      << "random_walk_inflation: " << random_walk_inflation << "\n"
      << "integration_noise_density: " << integration_noise_density << "\n"
      << "reintegrate_gyro_bias_threshold: " << reintegrate_gyro_bias_threshold << "  # [rad/s]\n"
      << "reintegrate_accel_bias_threshold: " << reintegrate_accel_bias_threshold << "  # [m/s^2]\n"
      << "max_sample_gap_ns: " << max_sample_gap_ns << "  # [ns]\n";
  return out.str();
}

}  // namespace dvio
