// ImuParams loaders and writer (see imu_params_io.h).
#include "dvio/io/imu_params_io.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "dvio/io/text_parsing.h"

namespace dvio {

ImuParams ImuParamsFromNoise(const ImuNoise& noise) {
  ImuParams p;
  p.gyro_noise_density = noise.gyro_noise_density;
  p.accel_noise_density = noise.accel_noise_density;
  p.gyro_random_walk = noise.gyro_random_walk;
  p.accel_random_walk = noise.accel_random_walk;
  if (noise.rate_hz > 0) p.rate_hz = noise.rate_hz;
  p.Validate();
  return p;
}

ImuParams LoadImuParamsFromEurocSensorYaml(const std::string& path) {
  const ImuNoise noise = LoadEurocImuNoise(path);
  try {
    return ImuParamsFromNoise(noise);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

ImuParams LoadImuParamsFromKalibrYaml(const std::string& path, const std::string& imu_name) {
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
    return ImuParamsFromNoise(noise);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

ImuParams LoadImuParams(const std::string& path) {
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

std::string ImuParamsToYaml(const ImuParams& p) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "# dvio ImuParams (factors/imu_params.h; io/imu_params_io.h)\n";
  VisitImuParamScalars(p, [&](const char* key, const auto& field, const char* unit) {
    out << key << ": " << field << "  # " << unit << "\n";
  });
  out << "gravity_w: [" << p.gravity_w.x() << ", " << p.gravity_w.y() << ", " << p.gravity_w.z()
      << "]  # [m/s^2]\n"
      << "scheme: " << ImuIntegrationSchemeName(p.scheme) << "\n";
  return out.str();
}

}  // namespace dvio
