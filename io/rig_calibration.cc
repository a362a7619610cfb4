// Rig calibration from EuRoC, Kalibr, DSO and URDF; formats in rig_calibration.h.
#include "dvio/io/rig_calibration.h"

#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

#include "dvio/io/text_parsing.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

int LineOf(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

double MaxAbs(const Eigen::MatrixXd& m) { return m.size() == 0 ? 0.0 : m.cwiseAbs().maxCoeff(); }

double TransformDifference(const SE3& a, const SE3& b) {
  return MaxAbs(a.matrix() - b.matrix());
}

std::string Fmt17(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

// rpy (fixed axes X, then Y, then Z: R = Rz(yaw) Ry(pitch) Rx(roll)), URDF's convention.
Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R) {
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(2, 1), R(2, 2)));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Eigen::Vector3d(roll, pitch, yaw);
}

}  // namespace

const CameraCalibration& RigCalibration::Camera(const std::string& name) const {
  std::string known;
  for (const auto& cam : cameras) {
    if (cam.name == name) return cam;
    known += (known.empty() ? "" : ", ") + cam.name;
  }
  throw std::out_of_range("rig (" + source + ") has no camera '" + name + "' (cameras: " + known + ")");
}

double RigMaxDifference(const RigCalibration& a, const RigCalibration& b) {
  if (a.cameras.size() != b.cameras.size()) throw std::invalid_argument("rigs have different camera counts");
  double diff = 0.0;
  for (const CameraCalibration& ca : a.cameras) {
    const CameraCalibration& cb = b.Camera(ca.name);
    if (ca.camera_model != cb.camera_model || ca.distortion_model != cb.distortion_model ||
        ca.distortion.size() != cb.distortion.size()) {
      throw std::invalid_argument("camera " + ca.name + ": models differ (" + ca.camera_model + "/" +
                                  ca.distortion_model + " vs " + cb.camera_model + "/" + cb.distortion_model + ")");
    }
    diff = std::max(diff, MaxAbs(ca.intrinsics - cb.intrinsics));
    for (size_t i = 0; i < ca.distortion.size(); ++i) diff = std::max(diff, std::abs(ca.distortion[i] - cb.distortion[i]));
    diff = std::max(diff, static_cast<double>(std::abs(ca.width - cb.width) + std::abs(ca.height - cb.height)));
    diff = std::max(diff, TransformDifference(ca.T_b_c, cb.T_b_c));
    if (ca.rate_hz > 0 && cb.rate_hz > 0) diff = std::max(diff, std::abs(ca.rate_hz - cb.rate_hz));
  }
  if (a.imu && b.imu) {
    diff = std::max(diff, TransformDifference(a.imu->T_b_i, b.imu->T_b_i));
    const ImuNoise &na = a.imu->noise, &nb = b.imu->noise;
    for (double d : {na.gyro_noise_density - nb.gyro_noise_density, na.gyro_random_walk - nb.gyro_random_walk,
                     na.accel_noise_density - nb.accel_noise_density, na.accel_random_walk - nb.accel_random_walk}) {
      diff = std::max(diff, std::abs(d));
    }
    if (na.rate_hz > 0 && nb.rate_hz > 0) diff = std::max(diff, std::abs(na.rate_hz - nb.rate_hz));
  }
  if (!a.inverse_response.empty() && !b.inverse_response.empty()) {
    if (a.inverse_response.size() != b.inverse_response.size()) {
      throw std::invalid_argument("photometric responses differ in length");
    }
    for (size_t i = 0; i < a.inverse_response.size(); ++i) {
      diff = std::max(diff, std::abs(a.inverse_response[i] - b.inverse_response[i]));
    }
  }
  return diff;
}

RigCalibration LoadRigFromEuroc(const std::string& dir) {
  fs::path mav0 = dir;
  if (fs::is_directory(mav0 / "mav0")) mav0 /= "mav0";
  if (!fs::is_directory(mav0)) throw ParseError(dir, 0, "no such folder (expected an EuRoC sequence or its mav0)");
  RigCalibration rig;
  rig.source = "euroc:" + mav0.string();
  std::vector<std::string> cams;
  for (const auto& entry : fs::directory_iterator(mav0)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("cam", 0) == 0 && fs::exists(entry.path() / "sensor.yaml")) {
      cams.push_back(name);
    }
  }
  std::sort(cams.begin(), cams.end());
  for (const std::string& name : cams) {
    rig.cameras.push_back(LoadEurocCameraYaml((mav0 / name / "sensor.yaml").string(), name));
  }
  if (rig.cameras.empty()) throw ParseError(mav0.string(), 0, "no camera folder with a sensor.yaml (mav0/cam0/sensor.yaml)");
  const fs::path imu_yaml = mav0 / "imu0" / "sensor.yaml";
  if (fs::exists(imu_yaml)) rig.imu = LoadEurocImuYaml(imu_yaml.string(), "imu0");
  return rig;
}

RigCalibration KalibrFromYaml(const YAML::Node& camchain_root, const std::string& camchain_yaml,
                              const YAML::Node* imu_root, const std::string& imu_yaml) {
  RigCalibration rig;
  rig.source = "kalibr:" + camchain_yaml;
  SE3 T_b_i;
  if (imu_root != nullptr) {
    const YAML::Node& root = *imu_root;
    // Kalibr's input imu.yaml is flat; its results file nests everything under imu0.
    const bool nested = root["imu0"] && root["imu0"].IsMap();
    const YAML::Node node = nested ? root["imu0"] : root;
    ImuCalibration imu;
    imu.name = "imu0";
    imu.noise.gyro_noise_density = YamlDouble(node, "gyroscope_noise_density", imu_yaml);
    imu.noise.gyro_random_walk = YamlDouble(node, "gyroscope_random_walk", imu_yaml);
    imu.noise.accel_noise_density = YamlDouble(node, "accelerometer_noise_density", imu_yaml);
    imu.noise.accel_random_walk = YamlDouble(node, "accelerometer_random_walk", imu_yaml);
    imu.noise.rate_hz = YamlDouble(node, "update_rate", imu_yaml);
    if (imu.noise.rate_hz <= 0) throw ParseError(imu_yaml, LineOf(node["update_rate"]), "update_rate must be positive");
    for (const char* key : {"gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
                            "accelerometer_random_walk"}) {
      if (YamlDouble(node, key, imu_yaml) < 0) {
        throw ParseError(imu_yaml, LineOf(node[key]), std::string(key) + " must be >= 0");
      }
    }
    if (node["T_i_b"]) T_b_i = YamlTransform(node, "T_i_b", imu_yaml).inverse();
    imu.T_b_i = T_b_i;
    rig.imu = imu;
  }
  const YAML::Node& root = camchain_root;
  for (int i = 0;; ++i) {
    const std::string name = "cam" + std::to_string(i);
    const YAML::Node node = root[name];
    if (!node) break;
    CameraCalibration cam;
    cam.name = name;
    const std::string model = node["camera_model"] ? node["camera_model"].as<std::string>() : "";
    if (model != "pinhole") {
      throw ParseError(camchain_yaml, LineOf(node), name + ": camera_model '" + model + "' is not supported (pinhole only)");
    }
    const std::vector<double> k = YamlDoubles(node, "intrinsics", camchain_yaml, 4);
    cam.intrinsics = Eigen::Vector4d(k[0], k[1], k[2], k[3]);
    const std::vector<double> res = YamlDoubles(node, "resolution", camchain_yaml, 2);
    if (res[0] < 1 || res[1] < 1 || res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]) || res[0] > 1e5 ||
        res[1] > 1e5) {
      throw ParseError(camchain_yaml, LineOf(node["resolution"]), name + ": resolution must be two positive integers");
    }
    cam.width = static_cast<int>(res[0]);
    cam.height = static_cast<int>(res[1]);
    try {
      cam.distortion_model = CanonicalDistortionModel(node["distortion_model"] ? node["distortion_model"].as<std::string>() : "");
    } catch (const std::invalid_argument& e) {
      throw ParseError(camchain_yaml, LineOf(node["distortion_model"]), name + ": " + e.what());
    }
    cam.distortion = YamlDoubles(node, "distortion_coeffs", camchain_yaml);
    if (static_cast<int>(cam.distortion.size()) != DistortionCoefficientCount(cam.distortion_model)) {
      throw ParseError(camchain_yaml, LineOf(node["distortion_coeffs"]),
                       name + ": distortion_coeffs has " + std::to_string(cam.distortion.size()) + " values, " +
                           cam.distortion_model + " takes " +
                           std::to_string(DistortionCoefficientCount(cam.distortion_model)));
    }
    const SE3 T_c_i = YamlTransform(node, "T_cam_imu", camchain_yaml);
    cam.T_b_c = T_b_i * T_c_i.inverse();
    if (node["timeshift_cam_imu"]) cam.time_offset_s = YamlDouble(node, "timeshift_cam_imu", camchain_yaml);
    rig.cameras.push_back(cam);
  }
  if (rig.cameras.empty()) throw ParseError(camchain_yaml, 0, "no 'cam0' entry (not a Kalibr camchain file?)");
  return rig;
}

RigCalibration LoadRigFromKalibr(const std::string& camchain_yaml, const std::string& imu_yaml) {
  YAML::Node imu_root;
  if (!imu_yaml.empty()) imu_root = LoadYamlFile(imu_yaml);
  return KalibrFromYaml(LoadYamlFile(camchain_yaml), camchain_yaml, imu_yaml.empty() ? nullptr : &imu_root, imu_yaml);
}

RigCalibration LoadRigFromKalibr(std::istream& camchain, const std::string& camchain_name, std::istream* imu,
                                 const std::string& imu_name) {
  YAML::Node imu_root;
  if (imu != nullptr) imu_root = LoadYamlText(ReadTextStream(*imu), imu_name);
  return KalibrFromYaml(LoadYamlText(ReadTextStream(camchain), camchain_name), camchain_name,
                        imu == nullptr ? nullptr : &imu_root, imu_name);
}

DsoCameraFile LoadDsoCameraFile(const std::string& path) {
  std::istringstream text(ReadTextFile(path));
  return LoadDsoCameraFile(text, path);
}

DsoCameraFile LoadDsoCameraFile(std::istream& text, const std::string& path) {
  std::vector<std::string> lines;
  for (std::string line; std::getline(text, line);) {
    while (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  while (!lines.empty() && Trim(lines.back()).empty()) lines.pop_back();
  if (lines.size() < 4) {
    throw ParseError(path, static_cast<int>(lines.size()),
                     "DSO camera.txt needs 4 lines (model+intrinsics, width height, output mode, output size), got " +
                         std::to_string(lines.size()));
  }
  auto numbers = [&](int line_index, size_t first) {
    const auto fields = SplitFields(lines[line_index], Delimiter::kWhitespace);
    std::vector<double> values;
    for (size_t i = first; i < fields.size(); ++i) {
      double v = 0;
      if (!ParseDouble(fields[i], &v) || !std::isfinite(v)) {
        throw ParseError(path, line_index + 1, "'" + std::string(fields[i]) + "' is not a finite number");
      }
      values.push_back(v);
    }
    return values;
  };
  DsoCameraFile file;
  CameraCalibration& cam = file.camera;
  const auto first = SplitFields(lines[0], Delimiter::kWhitespace);
  if (first.empty()) throw ParseError(path, 1, "empty first line");
  double probe = 0;
  const bool named = !ParseDouble(first[0], &probe);
  const std::string model = named ? std::string(first[0]) : "";
  const std::vector<double> p = numbers(0, named ? 1 : 0);
  size_t expected = 0;
  if (model == "RadTan" || (!named && p.size() == 8)) {
    cam.distortion_model = "radtan";
    expected = 8;
  } else if (model == "Pinhole") {
    cam.distortion_model = "none";
    expected = 5;  // fx fy cx cy 0
  } else if (model == "EquiDistant" || model == "KannalaBrandt") {
    cam.distortion_model = "equidistant";
    expected = 8;
  } else if (model == "FOV" || (!named && p.size() == 5)) {
    cam.distortion_model = "fov";
    expected = 5;
  } else {
    throw ParseError(path, 1, "unknown DSO camera model '" + (named ? model : std::to_string(p.size()) + " numbers") +
                                  "' (RadTan, Pinhole, EquiDistant, KannalaBrandt, FOV, or 8/5 bare numbers)");
  }
  if (p.size() != expected) {
    throw ParseError(path, 1, "model needs " + std::to_string(expected) + " numbers, got " + std::to_string(p.size()));
  }
  // An image size: two integers in [1, 1e5] (the output size too: a huge one was cast to
  // int, undefined behaviour found by tests/fuzz/dso_camera_fuzz).
  auto image_size = [&](int line_index, const char* what) {
    const std::vector<double> size = numbers(line_index, 0);
    if (size.size() != 2 || size[0] < 1 || size[1] < 1 || size[0] != std::floor(size[0]) ||
        size[1] != std::floor(size[1]) || size[0] > 1e5 || size[1] > 1e5) {
      throw ParseError(path, line_index + 1, std::string("expected the ") + what + " size 'width height' (integers in [1, 1e5])");
    }
    return std::pair<int, int>(static_cast<int>(size[0]), static_cast<int>(size[1]));
  };
  std::tie(cam.width, cam.height) = image_size(1, "input image");
  cam.intrinsics = Eigen::Vector4d(p[0], p[1], p[2], p[3]);
  if (p[2] < 1 && p[3] < 1) {
    // DSO's relative format (Undistort::readFromFile): scale by the size; the -0.5 moves
    // pixel centres from integral-over-[0,1] to sample-at-0.
    cam.intrinsics = Eigen::Vector4d(p[0] * cam.width, p[1] * cam.height, p[2] * cam.width - 0.5, p[3] * cam.height - 0.5);
  }
  if (cam.distortion_model != "none") cam.distortion.assign(p.begin() + 4, p.end());
  if (cam.intrinsics[0] <= 0 || cam.intrinsics[1] <= 0) throw ParseError(path, 1, "focal lengths must be positive");
  const std::string mode(Trim(lines[2]));
  if (mode == "crop" || mode == "full" || mode == "none") {
    file.output_mode = mode;
  } else {
    const std::vector<double> out = numbers(2, 0);
    if (out.size() != 5) throw ParseError(path, 3, "expected crop, full, none or 'fx fy cx cy 0'");
    file.output_mode = "custom";
    file.output_intrinsics = Eigen::Vector4d(out[0], out[1], out[2], out[3]);
    if (out[0] <= 0 || out[1] <= 0) throw ParseError(path, 3, "output focal lengths must be positive");
  }
  std::tie(file.output_width, file.output_height) = image_size(3, "output");
  return file;
}

std::vector<double> LoadDsoPhotometricResponse(const std::string& path) {
  std::istringstream text(ReadTextFile(path));
  return LoadDsoPhotometricResponse(text, path);
}

std::vector<double> LoadDsoPhotometricResponse(std::istream& text, const std::string& path) {
  std::vector<double> values;
  int line_number = 0;
  for (std::string line; std::getline(text, line);) {
    ++line_number;
    for (std::string_view f : SplitFields(line, Delimiter::kWhitespace)) {
      double v = 0;
      if (!ParseDouble(f, &v) || !std::isfinite(v)) {
        throw ParseError(path, line_number, "'" + std::string(f) + "' is not a finite number");
      }
      if (!values.empty() && v < values.back()) {
        throw ParseError(path, line_number, "inverse response must be non-decreasing (value " +
                                                std::to_string(values.size()) + " decreases)");
      }
      values.push_back(v);
    }
  }
  if (values.size() < 2) throw ParseError(path, 0, "photometric response needs at least 2 values");
  return values;
}

RigCalibration LoadRigFromDso(const std::string& camera_txt, const std::string& pcalib_txt, const SE3& T_b_c,
                              const std::optional<ImuCalibration>& imu) {
  RigCalibration rig;
  rig.source = "dso:" + camera_txt;
  DsoCameraFile file = LoadDsoCameraFile(camera_txt);
  file.camera.T_b_c = T_b_c;
  rig.cameras.push_back(file.camera);
  rig.imu = imu;
  if (!pcalib_txt.empty()) rig.inverse_response = LoadDsoPhotometricResponse(pcalib_txt);
  return rig;
}

namespace {

// The URDF text must be UTF-8 without NUL bytes: TinyXML 2.6.2 (urdfdom's parser) skips a
// UTF-8 lead byte's continuation bytes without looking for the end of the text, so a
// sequence cut short at the end made it read past the buffer (found by tests/fuzz/urdf_fuzz).
// No '%' either: urdfdom logs parts of the file (a malformed attribute value) through
// console_bridge as a printf format string, so "%n" in a value wrote through a null pointer
// (SEGV, found by the same fuzzer); no URDF dvio reads needs the character.
void CheckUtf8(const std::string& text, const std::string& path) {
  int line = 1;
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') ++line;
    if (c == 0) throw ParseError(path, line, "NUL byte in the URDF text");
    if (c == '%') {
      throw ParseError(path, line,
                       "'%' in the URDF text (urdfdom would pass it to printf as a format)");
    }
    const int more = c < 0x80 ? 0 : (c >= 0xC2 && c <= 0xDF) ? 1 : (c >= 0xE0 && c <= 0xEF) ? 2
                                                              : (c >= 0xF0 && c <= 0xF4) ? 3 : -1;
    bool ok = more >= 0 && i + more < text.size();
    for (int k = 1; ok && k <= more; ++k) ok = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
    if (!ok) {
      char byte[8];
      std::snprintf(byte, sizeof(byte), "0x%02X", c);
      throw ParseError(path, line, std::string("invalid UTF-8 at byte ") + byte + " (the URDF must be UTF-8 text)");
    }
    i += static_cast<size_t>(more) + 1;
  }
}

// The joints must form a tree: no joint whose parent is its child, no link that is the
// child of two joints, no cycle. urdfdom 3.0 keeps a link's children as shared_ptrs, so a
// cycle among the joints made the links own each other: the model leaked (on urdfdom's
// error path too, where it never reaches us; found by tests/fuzz/urdf_fuzz), and a cycle
// reachable from the root would have made the walk below endless. Checked on the same
// TinyXML DOM urdfdom builds (urdfdom links TinyXML 2.6.2, which is on
// urdfdom::urdfdom_model's link interface and in dvio.pc, and parses with
// TiXmlDocument::Parse; a joint's links are the `link` attributes of its first <parent>
// and <child>, as urdfdom reads them), before urdfdom sees the text. A text TinyXML does
// not parse is left to urdfdom's message.
void CheckJointTree(const std::string& text, const std::string& path) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) return;
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) return;
  struct ParentJoint {
    std::string joint, parent;
    int line = 0;
  };
  std::map<std::string, ParentJoint> parent_of;  // child link -> the joint naming it
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j != nullptr; j = j->NextSiblingElement("joint")) {
    const TiXmlElement* parent = j->FirstChildElement("parent");
    const TiXmlElement* child = j->FirstChildElement("child");
    const char* parent_link = parent != nullptr ? parent->Attribute("link") : nullptr;
    const char* child_link = child != nullptr ? child->Attribute("link") : nullptr;
    if (parent_link == nullptr || child_link == nullptr) continue;  // urdfdom's error
    const char* name = j->Attribute("name");
    const std::string joint = name != nullptr ? name : "";
    if (std::string(parent_link) == child_link) {
      throw ParseError(path, j->Row(), "joint '" + joint + "' has link '" + child_link + "' as parent and child");
    }
    const auto [it, inserted] = parent_of.emplace(child_link, ParentJoint{joint, parent_link, j->Row()});
    if (!inserted) {
      throw ParseError(path, j->Row(), "link '" + std::string(child_link) + "' is the child of joint '" + joint +
                                           "' and of joint '" + it->second.joint + "' (line " +
                                           std::to_string(it->second.line) + "); the joints must form a tree");
    }
  }
  // Every link has at most one parent now: a cycle is a parent chain that comes back.
  std::map<std::string, int> state;  // 1: on the chain being followed, 2: leads to a root
  for (const auto& start : parent_of) {
    std::vector<std::string> chain;
    std::string link = start.first;
    while (state[link] == 0) {
      state[link] = 1;
      chain.push_back(link);
      const auto it = parent_of.find(link);
      if (it == parent_of.end()) break;
      link = it->second.parent;
    }
    if (state[link] == 1 && link != chain.back()) {  // back on the chain (a root ends it at itself)
      const ParentJoint& j = parent_of.at(link);
      throw ParseError(path, j.line, "joint '" + j.joint + "' closes a cycle of joints through link '" + link +
                                         "'; the joints must form a tree");
    }
    for (const std::string& l : chain) state[l] = 2;
  }
}

}  // namespace

std::map<std::string, SE3> LoadUrdfTransforms(const std::string& urdf_path, const std::string& root_link) {
  std::istringstream xml(ReadTextFile(urdf_path));
  return LoadUrdfTransforms(xml, urdf_path, root_link);
}

std::map<std::string, SE3> LoadUrdfTransforms(std::istream& in, const std::string& urdf_path,
                                              const std::string& root_link) {
  const std::string xml = ReadTextStream(in);
  CheckUtf8(xml, urdf_path);
  CheckJointTree(xml, urdf_path);
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  if (!model) throw ParseError(urdf_path, 0, "urdfdom could not parse the URDF (its message is printed above)");
  if (!model->getLink(root_link)) throw ParseError(urdf_path, 0, "no link '" + root_link + "'");
  std::map<std::string, SE3> transforms;
  transforms[root_link] = SE3();
  // Depth first without recursion (a long chain of joints must not overflow the stack).
  std::vector<std::string> open = {root_link};
  while (!open.empty()) {
    const std::string link_name = open.back();
    open.pop_back();
    const urdf::LinkConstSharedPtr link = model->getLink(link_name);
    for (const urdf::JointSharedPtr& joint : link->child_joints) {
      if (joint->type != urdf::Joint::FIXED) {
        throw ParseError(urdf_path, 0, "joint '" + joint->name + "' is not fixed (a sensor rig is rigid)");
      }
      const urdf::Pose& pose = joint->parent_to_joint_origin_transform;
      const Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
      const SE3 T_parent_child(q, Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z));
      const bool first = transforms.emplace(joint->child_link_name, transforms.at(link_name) * T_parent_child).second;
      // CheckJointTree makes the joints a tree: no link is reached twice.
      if (!first) throw ParseError(urdf_path, 0, "link '" + joint->child_link_name + "' is reached twice");
      open.push_back(joint->child_link_name);
    }
  }
  return transforms;
}

RigCalibration LoadRigFromUrdf(const std::string& urdf_path, const RigCalibration& intrinsics,
                               const std::string& root_link) {
  const std::map<std::string, SE3> T = LoadUrdfTransforms(urdf_path, root_link);
  RigCalibration rig = intrinsics;
  rig.source = "urdf:" + urdf_path;
  for (CameraCalibration& cam : rig.cameras) {
    const auto it = T.find(cam.name);
    if (it == T.end()) throw ParseError(urdf_path, 0, "no link '" + cam.name + "' connected to '" + root_link + "'");
    cam.T_b_c = it->second;
  }
  if (rig.imu) {
    const auto it = T.find(rig.imu->name);
    if (it == T.end()) throw ParseError(urdf_path, 0, "no link '" + rig.imu->name + "' connected to '" + root_link + "'");
    rig.imu->T_b_i = it->second;
  }
  return rig;
}

void WriteUrdf(const std::string& path, const RigCalibration& rig, const std::string& robot_name) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  const std::string imu_name = rig.imu ? rig.imu->name : "imu0";
  const SE3 T_b_i = rig.imu ? rig.imu->T_b_i : SE3();
  auto origin = [](const SE3& T) {
    const Eigen::Vector3d& p = T.translation();
    const Eigen::Vector3d rpy = RollPitchYaw(T.rotation().matrix());
    return "<origin xyz=\"" + Fmt17(p.x()) + " " + Fmt17(p.y()) + " " + Fmt17(p.z()) + "\" rpy=\"" + Fmt17(rpy.x()) +
           " " + Fmt17(rpy.y()) + " " + Fmt17(rpy.z()) + "\"/>";
  };
  out << "<?xml version=\"1.0\"?>\n"
      << "<!-- " << robot_name << ": sensor rig kinematics written by dvio::WriteUrdf from " << rig.source
      << ".\n     Frames: body (EuRoC's B), " << imu_name
      << " (IMU), one link per camera; joint origins are T_parent_child. -->\n"
      << "<robot name=\"" << robot_name << "\">\n  <link name=\"body\"/>\n  <link name=\"" << imu_name << "\"/>\n";
  for (const auto& cam : rig.cameras) out << "  <link name=\"" << cam.name << "\"/>\n";
  out << "  <joint name=\"body_to_" << imu_name << "\" type=\"fixed\">\n    <parent link=\"body\"/>\n    <child link=\""
      << imu_name << "\"/>\n    " << origin(T_b_i) << "\n  </joint>\n";
  for (const auto& cam : rig.cameras) {
    out << "  <joint name=\"" << imu_name << "_to_" << cam.name << "\" type=\"fixed\">\n    <parent link=\"" << imu_name
        << "\"/>\n    <child link=\"" << cam.name << "\"/>\n    " << origin(T_b_i.inverse() * cam.T_b_c)
        << "\n  </joint>\n";
  }
  out << "</robot>\n";
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace dvio
