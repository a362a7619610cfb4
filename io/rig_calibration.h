// One rig description (cameras + IMU + photometric response) from any calibration source:
//  * EuRoC ASL:  mav0/<camN>/sensor.yaml, mav0/imu0/sensor.yaml (T_BS = T_b_sensor)
//  * Kalibr:     camchain-imucam.yaml (camN: T_cam_imu = T_c_i, intrinsics, distortion,
//                resolution, timeshift_cam_imu) + imu.yaml (flat "imu.yaml" input file, or
//                the "imu0:" results file whose T_i_b gives the body frame)
//  * DSO:        camera.txt (Engel et al. 2017 file format: line 1 model + intrinsics, line 2
//                input size, lines 3-4 output rectification) + pcalib.txt (inverse response
//                G^-1, 2^bits values); DSO has no extrinsics, so T_b_c is passed in
//  * URDF:       urdfdom model, fixed joints body -> imu0 -> cam0 (kinematics only: URDF
//                has no intrinsics, so they come from another source)
// The body frame is the IMU frame for EuRoC and Kalibr (T_b_i = I) unless a source says
// otherwise. See urdf/euroc_rig.urdf for the shipped EuRoC rig.
#pragma once

#include <istream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dvio/io/calibration.h"

namespace dvio {

struct RigCalibration {
  std::vector<CameraCalibration> cameras;  // cam0 first
  std::optional<ImuCalibration> imu;
  std::vector<double> inverse_response;    // DSO pcalib G^-1 (empty: none)
  std::string source;                      // e.g. "euroc:/path/mav0"

  // The camera called `name`; throws std::out_of_range naming the known ones.
  const CameraCalibration& Camera(const std::string& name) const;
};

// Largest absolute difference between two rigs over everything both define: per camera
// (matched by name) intrinsics, distortion, resolution, T_b_c (rotation-matrix and
// translation entries), rate if both > 0; IMU T_b_i and noise if both have it. Throws
// std::invalid_argument if the camera names differ or the models disagree.
double RigMaxDifference(const RigCalibration& a, const RigCalibration& b);

// EuRoC: every mav0/cam*/sensor.yaml and mav0/imu0/sensor.yaml (each optional, but at
// least one camera). `mav0_dir` may be the sequence folder or its mav0.
RigCalibration LoadRigFromEuroc(const std::string& mav0_dir);

// Kalibr. `imu_yaml` may be empty (body = IMU, no noise model).
RigCalibration LoadRigFromKalibr(const std::string& camchain_yaml, const std::string& imu_yaml = "");
// The same from streams (e.g. in-memory text; `imu` may be null); the names stand for the
// files in messages.
RigCalibration LoadRigFromKalibr(std::istream& camchain, const std::string& camchain_name, std::istream* imu,
                                 const std::string& imu_name);
// ... and from parsed YAML roots (LoadYamlText; `imu_root` may be null).
RigCalibration KalibrFromYaml(const YAML::Node& camchain_root, const std::string& camchain_name,
                              const YAML::Node* imu_root, const std::string& imu_name);

// DSO camera.txt: the input camera; rectification settings kept for the frontend.
struct DsoCameraFile {
  CameraCalibration camera;         // name "cam0", T_b_c identity
  std::string output_mode;          // "crop", "full", "none" or "custom"
  Eigen::Vector4d output_intrinsics = Eigen::Vector4d::Zero();  // "custom" only
  int output_width = 0, output_height = 0;
};
DsoCameraFile LoadDsoCameraFile(const std::string& camera_txt);
// pcalib: G^-1 values on one line, at least 2, finite, non-decreasing.
std::vector<double> LoadDsoPhotometricResponse(const std::string& pcalib_txt);
// Both from a stream (e.g. in-memory text); `name` stands for the file in messages.
DsoCameraFile LoadDsoCameraFile(std::istream& in, const std::string& name);
std::vector<double> LoadDsoPhotometricResponse(std::istream& in, const std::string& name);
// camera.txt (+ pcalib if non-empty) with the given extrinsic and optional IMU.
RigCalibration LoadRigFromDso(const std::string& camera_txt, const std::string& pcalib_txt, const SE3& T_b_c,
                              const std::optional<ImuCalibration>& imu = std::nullopt);

// URDF: T_root_link for every link reachable from `root_link` through fixed joints
// (ParseError if the file does not parse, the root is missing, or a joint is not fixed).
std::map<std::string, SE3> LoadUrdfTransforms(const std::string& urdf_path, const std::string& root_link = "body");
// The same from a stream (URDF XML text); `name` stands for the file in messages.
std::map<std::string, SE3> LoadUrdfTransforms(std::istream& in, const std::string& name,
                                              const std::string& root_link = "body");
// URDF extrinsics applied to `intrinsics` (cameras matched by link name; IMU link by
// intrinsics.imu->name): a copy of it with T_b_c / T_b_i from the URDF.
RigCalibration LoadRigFromUrdf(const std::string& urdf_path, const RigCalibration& intrinsics,
                               const std::string& root_link = "body");
// Writes the rig's kinematics as URDF (links body, imu, cameras; fixed joints body->imu
// ->camera, rpy with 17 significant digits so it round-trips to ~1e-16).
void WriteUrdf(const std::string& path, const RigCalibration& rig, const std::string& robot_name = "euroc_rig");

}  // namespace dvio
