// Sensor calibration structs shared by every dvio module, and their EuRoC loaders.
//
// EuRoC sensor.yaml (Burri et al. IJRR 2016, "sensor.yaml" per sensor folder):
//   camera: T_BS (4x4 row-major, sensor in body), rate_hz, resolution [w, h],
//           camera_model (pinhole), intrinsics [fu, fv, cu, cv], distortion_model
//           (radial-tangential), distortion_coefficients [k1, k2, p1, p2]
//   imu:    T_BS, rate_hz, gyroscope_noise_density [rad/s/sqrt(Hz)], gyroscope_random_walk
//           [rad/s^2/sqrt(Hz)], accelerometer_noise_density [m/s^2/sqrt(Hz)],
//           accelerometer_random_walk [m/s^3/sqrt(Hz)]
// The files start with OpenCV's "%YAML:1.0" directive, which is not YAML (OpenCV's
// FileStorage reads it, yaml-cpp does not); LoadYamlFile drops it and parses the rest.
// Noise densities are continuous-time; discrete sigma = density * sqrt(rate_hz).
//
// Rotation blocks are projected onto SO(3) (SVD, nearest rotation in Frobenius norm):
// EuRoC's matrices carry 12 digits, orthonormal only to ~1e-12.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <istream>
#include <string>
#include <vector>

#include "dvio/graph/se3.h"

namespace dvio {

// Distortion model names (canonical): "none", "radtan" (k1 k2 p1 p2 [k3]), "equidistant"
// (k1..k4, Kannala-Brandt), "fov" (omega). EuRoC's "radial-tangential" and Kalibr's
// "radtan"/"equi"/"equidistant" map onto these.
struct CameraCalibration {
  std::string name = "cam0";          // sensor name (folder name in EuRoC)
  std::string camera_model = "pinhole";  // projection model
  int width = 0;                       // image width [px]
  int height = 0;                      // image height [px]
  Eigen::Vector4d intrinsics = Eigen::Vector4d::Zero();  // fu, fv, cu, cv [px]
  std::string distortion_model = "none";
  std::vector<double> distortion;      // coefficients in the order of distortion_model
  SE3 T_b_c;                           // camera in body (body = IMU for EuRoC)
  double rate_hz = 0.0;                // nominal frame rate [Hz] (0: unknown)
  double time_offset_s = 0.0;          // t_imu = t_cam + time_offset_s (Kalibr timeshift)
};

// Continuous-time IMU noise model (Kalibr/EuRoC convention).
struct ImuNoise {
  double gyro_noise_density = 0.0;   // [rad/s/sqrt(Hz)]
  double gyro_random_walk = 0.0;     // [rad/s^2/sqrt(Hz)]
  double accel_noise_density = 0.0;  // [m/s^2/sqrt(Hz)]
  double accel_random_walk = 0.0;    // [m/s^3/sqrt(Hz)]
  double rate_hz = 0.0;              // sample rate [Hz]
};

struct ImuCalibration {
  std::string name = "imu0";
  SE3 T_b_i;  // IMU in body (identity for EuRoC)
  ImuNoise noise;
};

// Canonical distortion model name for an EuRoC/Kalibr/DSO spelling; throws
// std::invalid_argument for an unknown one.
std::string CanonicalDistortionModel(const std::string& name);
// Number of coefficients a canonical model takes (radtan: 4 or 5 accepted; returns 4).
int DistortionCoefficientCount(const std::string& canonical_model);

// YAML helpers with located errors (all throw ParseError naming the file and line).
YAML::Node LoadYamlFile(const std::string& path);
// The same on text already read; `name` stands for the file in messages.
YAML::Node LoadYamlText(std::string text, const std::string& name);
double YamlDouble(const YAML::Node& parent, const std::string& key, const std::string& path);
std::vector<double> YamlDoubles(const YAML::Node& parent, const std::string& key, const std::string& path,
                                int expected_count = -1);
// A 4x4 transform given either as {rows: 4, cols: 4, data: [16]} (EuRoC) or as a list of
// four rows (Kalibr); the rotation is projected onto SO(3) and the last row checked.
SE3 YamlTransform(const YAML::Node& parent, const std::string& key, const std::string& path);

// Nearest rotation (SVD) and transform from a 4x4 matrix; throws std::invalid_argument
// if the rotation block is far from orthonormal (> 1e-6) or the last row is not 0 0 0 1.
SE3 TransformFromMatrix(const Eigen::Matrix4d& T);

// EuRoC mav0/<cam>/sensor.yaml. `name` defaults to the parent folder name.
CameraCalibration LoadEurocCameraYaml(const std::string& path, const std::string& name = "");
// EuRoC mav0/imu0/sensor.yaml: the noise model, and T_BS.
ImuNoise LoadEurocImuNoise(const std::string& path);
ImuCalibration LoadEurocImuYaml(const std::string& path, const std::string& name = "");
// The same from a stream (e.g. in-memory text): `display_name` stands for the file in
// messages; `name` is the camera/IMU name as given (no folder default).
CameraCalibration LoadEurocCameraYaml(std::istream& in, const std::string& display_name, const std::string& name);
ImuCalibration LoadEurocImuYaml(std::istream& in, const std::string& display_name, const std::string& name);
// ... and from a parsed YAML root (`path` for messages).
CameraCalibration CameraFromYaml(const YAML::Node& root, const std::string& path, const std::string& name);
ImuNoise ImuNoiseFromYaml(const YAML::Node& root, const std::string& path);
ImuCalibration ImuFromYaml(const YAML::Node& root, const std::string& path, const std::string& name);

}  // namespace dvio
