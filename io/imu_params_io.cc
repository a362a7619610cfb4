// ImuParams loaders and writer (see imu_params_io.h).
#include "dvio/io/imu_params_io.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "dvio/config/options_yaml.h"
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

ImuParams LoadImuParams(const std::string& path) { return LoadOptionsFile<ImuParams>(path); }

std::string ImuParamsToYaml(const ImuParams& p) {
  return OptionsToYaml(p, "dvio ImuParams (factors/imu_params.h; io/imu_params_io.h)");
}

}  // namespace dvio
