// ImuParams loaders and checks (see imu_params.h; Forster et al. T-RO 2017 sec. IV-A).
#include "dvio/factors/imu_params.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "dvio/io/calibration.h"
#include "dvio/io/text_parsing.h"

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
  VisitImuParamScalars(p, [&](const char* key, auto& field, const char*) {
    if (!root[key]) return;
    if constexpr (std::is_same_v<std::decay_t<decltype(field)>, int64_t>) {
      const double value = YamlDouble(root, key, path);
      if (value != std::floor(value) || value < 0) {
        throw ParseError(path, root[key].Mark().line + 1,
                         std::string("'") + key + "' must be a non-negative integer");
      }
      field = static_cast<int64_t>(value);
    } else {
      field = YamlDouble(root, key, path);
    }
  });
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
  out << "# dvio ImuParams (factors/imu_params.h)\n";
  VisitImuParamScalars(*this, [&](const char* key, const auto& field, const char* unit) {
    out << key << ": " << field << "  # " << unit << "\n";
  });
  out << "gravity_w: [" << gravity_w.x() << ", " << gravity_w.y() << ", " << gravity_w.z()
      << "]  # [m/s^2]\n"
      << "scheme: " << ImuIntegrationSchemeName(scheme) << "\n";
  return out.str();
}

}  // namespace dvio
