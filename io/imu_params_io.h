// Loading and saving ImuParams (factors/imu_params.h): EuRoC imu0/sensor.yaml, Kalibr
// imu.yaml and dvio's own options YAML. Each loader throws ParseError (file:line) for a
// missing or ill-typed key and for values ImuParams::Validate refuses.
#pragma once

#include <string>

#include "dvio/factors/imu_params.h"
#include "dvio/io/calibration.h"

namespace dvio {

// EuRoC mav0/imu0/sensor.yaml (via io/calibration.h's loader); other fields default.
ImuParams LoadImuParamsFromEurocSensorYaml(const std::string& path);
// Kalibr imu.yaml: imu0: {accelerometer_noise_density, accelerometer_random_walk,
// gyroscope_noise_density, gyroscope_random_walk, update_rate}. `imu_name` "imu0".
ImuParams LoadImuParamsFromKalibrYaml(const std::string& path, const std::string& imu_name = "imu0");
// The noise densities of a calibration; other fields default. Throws std::invalid_argument.
ImuParams ImuParamsFromNoise(const ImuNoise& noise);
// dvio's own options file: every ImuParams field by name (any subset; missing = default).
ImuParams LoadImuParams(const std::string& path);
// The options as YAML (the format LoadImuParams reads), written next to results.
std::string ImuParamsToYaml(const ImuParams& params);

}  // namespace dvio
