// EuRoC sensor.yaml loaders and YAML helpers; see calibration.h.
#include "dvio/io/calibration.h"

#include <Eigen/SVD>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

int LineOf(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

YAML::Node Require(const YAML::Node& parent, const std::string& key, const std::string& path) {
  if (!parent.IsMap()) throw ParseError(path, LineOf(parent), "expected a YAML map holding '" + key + "'");
  YAML::Node node = parent[key];
  if (!node) throw ParseError(path, LineOf(parent), "missing key '" + key + "'");
  return node;
}

double NodeDouble(const YAML::Node& node, const std::string& what, const std::string& path) {
  if (!node.IsScalar()) throw ParseError(path, LineOf(node), what + " must be a number");
  double value = 0.0;
  if (!ParseDouble(node.Scalar(), &value) || !std::isfinite(value)) {
    throw ParseError(path, LineOf(node), what + " '" + node.Scalar() + "' is not a finite number");
  }
  return value;
}

std::string FolderName(const std::string& path) {
  return std::filesystem::absolute(path).parent_path().filename().string();
}

}  // namespace

std::string CanonicalDistortionModel(const std::string& name) {
  if (name == "none" || name.empty()) return "none";
  if (name == "radial-tangential" || name == "radtan" || name == "plumb_bob" || name == "RadTan") {
    return "radtan";
  }
  if (name == "equidistant" || name == "equi" || name == "EquiDistant" || name == "KannalaBrandt") {
    return "equidistant";
  }
  if (name == "fov" || name == "FOV") return "fov";
  throw std::invalid_argument("unknown distortion model '" + name +
                              "' (known: none, radial-tangential/radtan, equidistant/equi, fov)");
}

int DistortionCoefficientCount(const std::string& canonical_model) {
  if (canonical_model == "none") return 0;
  if (canonical_model == "radtan" || canonical_model == "equidistant") return 4;
  if (canonical_model == "fov") return 1;
  throw std::invalid_argument("unknown distortion model '" + canonical_model + "'");
}

YAML::Node LoadYamlFile(const std::string& path) { return LoadYamlText(ReadTextFile(path), path); }

YAML::Node LoadYamlText(std::string text, const std::string& path) {
  // OpenCV's "%YAML:1.0" first line is not a valid YAML directive; blank it (keeping the
  // line count so error lines stay right).
  if (text.rfind("%YAML:", 0) == 0) {
    const size_t eol = text.find('\n');
    text = "#" + text.substr(1, eol == std::string::npos ? std::string::npos : eol - 1) +
           (eol == std::string::npos ? "" : text.substr(eol));
  }
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) throw ParseError(path, 0, "expected a YAML map at the top level");
    return root;
  } catch (const YAML::Exception& e) {
    throw ParseError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "YAML syntax error: " + e.msg);
  }
}

double YamlDouble(const YAML::Node& parent, const std::string& key, const std::string& path) {
  return NodeDouble(Require(parent, key, path), "'" + key + "'", path);
}

std::vector<double> YamlDoubles(const YAML::Node& parent, const std::string& key, const std::string& path,
                                int expected_count) {
  const YAML::Node node = Require(parent, key, path);
  if (!node.IsSequence()) throw ParseError(path, LineOf(node), "'" + key + "' must be a list of numbers");
  std::vector<double> values;
  for (size_t i = 0; i < node.size(); ++i) {
    values.push_back(NodeDouble(node[i], "'" + key + "'[" + std::to_string(i) + "]", path));
  }
  if (expected_count >= 0 && static_cast<int>(values.size()) != expected_count) {
    throw ParseError(path, LineOf(node), "'" + key + "' has " + std::to_string(values.size()) +
                                             " values, expected " + std::to_string(expected_count));
  }
  return values;
}

SE3 TransformFromMatrix(const Eigen::Matrix4d& T) {
  if (!T.allFinite()) throw std::invalid_argument("transform has non-finite entries");
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    throw std::invalid_argument("transform's last row is not [0 0 0 1]");
  }
  const Eigen::Matrix3d M = T.topLeftCorner<3, 3>();
  const double orthogonality = (M.transpose() * M - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-6 || M.determinant() < 0.0) {
    throw std::invalid_argument("rotation block is not a rotation (|R^T R - I| = " +
                                std::to_string(orthogonality) + ", det " + std::to_string(M.determinant()) + ")");
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  return SE3(SO3(Eigen::Quaterniond(R)), T.topRightCorner<3, 1>());
}

SE3 YamlTransform(const YAML::Node& parent, const std::string& key, const std::string& path) {
  const YAML::Node node = Require(parent, key, path);
  Eigen::Matrix4d T;
  if (node.IsMap()) {
    const std::vector<double> data = YamlDoubles(node, "data", path, 16);
    const double rows = YamlDouble(node, "rows", path), cols = YamlDouble(node, "cols", path);
    if (rows != 4 || cols != 4) throw ParseError(path, LineOf(node), "'" + key + "' must be 4x4");
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T(r, c) = data[4 * r + c];
  } else if (node.IsSequence() && node.size() == 4) {
    for (int r = 0; r < 4; ++r) {
      const YAML::Node row = node[r];
      if (!row.IsSequence() || row.size() != 4) {
        throw ParseError(path, LineOf(row), "'" + key + "' row " + std::to_string(r) + " must have 4 numbers");
      }
      for (int c = 0; c < 4; ++c) T(r, c) = NodeDouble(row[c], "'" + key + "' entry", path);
    }
  } else {
    throw ParseError(path, LineOf(node), "'" + key + "' must be {rows, cols, data} or a list of 4 rows");
  }
  try {
    return TransformFromMatrix(T);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, LineOf(node), "'" + key + "': " + e.what());
  }
}

CameraCalibration LoadEurocCameraYaml(const std::string& path, const std::string& name) {
  return CameraFromYaml(LoadYamlFile(path), path, name.empty() ? FolderName(path) : name);
}

CameraCalibration LoadEurocCameraYaml(std::istream& in, const std::string& path, const std::string& name) {
  return CameraFromYaml(LoadYamlText(ReadTextStream(in), path), path, name);
}

CameraCalibration CameraFromYaml(const YAML::Node& root, const std::string& path, const std::string& name) {
  CameraCalibration cam;
  cam.name = name;
  cam.T_b_c = YamlTransform(root, "T_BS", path);
  cam.rate_hz = YamlDouble(root, "rate_hz", path);
  const std::vector<double> resolution = YamlDoubles(root, "resolution", path, 2);
  if (resolution[0] < 1 || resolution[1] < 1 || resolution[0] != std::floor(resolution[0]) ||
      resolution[1] != std::floor(resolution[1]) || resolution[0] > 1e5 || resolution[1] > 1e5) {
    throw ParseError(path, LineOf(root["resolution"]), "resolution must be two positive integers");
  }
  cam.width = static_cast<int>(resolution[0]);
  cam.height = static_cast<int>(resolution[1]);
  cam.camera_model = Require(root, "camera_model", path).as<std::string>();
  if (cam.camera_model != "pinhole") {
    throw ParseError(path, LineOf(root["camera_model"]),
                     "camera_model '" + cam.camera_model + "' is not supported (pinhole only)");
  }
  const std::vector<double> k = YamlDoubles(root, "intrinsics", path, 4);
  cam.intrinsics = Eigen::Vector4d(k[0], k[1], k[2], k[3]);
  if (k[0] <= 0 || k[1] <= 0) throw ParseError(path, LineOf(root["intrinsics"]), "focal lengths must be positive");
  try {
    cam.distortion_model = CanonicalDistortionModel(Require(root, "distortion_model", path).as<std::string>());
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, LineOf(root["distortion_model"]), e.what());
  }
  cam.distortion = YamlDoubles(root, "distortion_coefficients", path);
  const int expected = DistortionCoefficientCount(cam.distortion_model);
  if (static_cast<int>(cam.distortion.size()) != expected &&
      !(cam.distortion_model == "radtan" && cam.distortion.size() == 5)) {
    throw ParseError(path, LineOf(root["distortion_coefficients"]),
                     "distortion_coefficients has " + std::to_string(cam.distortion.size()) + " values, " +
                         cam.distortion_model + " takes " + std::to_string(expected));
  }
  return cam;
}

ImuNoise LoadEurocImuNoise(const std::string& path) { return ImuNoiseFromYaml(LoadYamlFile(path), path); }

ImuNoise ImuNoiseFromYaml(const YAML::Node& root, const std::string& path) {
  ImuNoise noise;
  noise.rate_hz = YamlDouble(root, "rate_hz", path);
  noise.gyro_noise_density = YamlDouble(root, "gyroscope_noise_density", path);
  noise.gyro_random_walk = YamlDouble(root, "gyroscope_random_walk", path);
  noise.accel_noise_density = YamlDouble(root, "accelerometer_noise_density", path);
  noise.accel_random_walk = YamlDouble(root, "accelerometer_random_walk", path);
  if (noise.rate_hz <= 0) throw ParseError(path, LineOf(root["rate_hz"]), "rate_hz must be positive");
  for (const char* key : {"gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
                          "accelerometer_random_walk"}) {
    if (root[key].as<double>() < 0) throw ParseError(path, LineOf(root[key]), std::string(key) + " must be >= 0");
  }
  return noise;
}

ImuCalibration LoadEurocImuYaml(const std::string& path, const std::string& name) {
  return ImuFromYaml(LoadYamlFile(path), path, name.empty() ? FolderName(path) : name);
}

ImuCalibration LoadEurocImuYaml(std::istream& in, const std::string& path, const std::string& name) {
  return ImuFromYaml(LoadYamlText(ReadTextStream(in), path), path, name);
}

ImuCalibration ImuFromYaml(const YAML::Node& root, const std::string& path, const std::string& name) {
  ImuCalibration imu;
  imu.name = name;
  imu.noise = ImuNoiseFromYaml(root, path);
  imu.T_b_i = YamlTransform(root, "T_BS", path);
  return imu;
}

}  // namespace dvio
