// The rendered room sequence the `dvio run`/`dvio corrupt` tests run on (an ASL folder of
// 376x240 frames at 20 Hz, camera = body, moving along Pose(k)), with a small VO config and
// a static IMU. Shared by tests/app/run_command_test.cc and tests/app/fault_table_test.cc.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "dvio/camera/camera_model.h"
#include "tests/frontend/test_scene.h"
#include "tests/support/temp_dir.h"

namespace dvio::testing {

// Camera (= body) pose of frame k in the world (T_w_c).
inline SE3 Pose(int k) {
  const double t = 0.05 * k;
  return SE3(SO3::Exp(Eigen::Vector3d(0.03 * std::sin(0.7 * t), 0.15 * std::sin(0.4 * t), 0.02 * t)),
             Eigen::Vector3d(0.8 * std::sin(0.5 * t), 0.2 * std::sin(0.9 * t), 0.5 * std::sin(0.3 * t)));
}

inline constexpr int64_t kT0 = 1'000'000'000'000LL;  // first image [ns]; frames every 50 ms

// Writes a rendered room sequence (ASL) into `dir`/seq/mav0 and returns a small VO config;
// frames all at Pose(0) when `still`; frame `black_frame` (if >= 0) all black.
inline std::string WriteRoomSequence(TempDir& dir, int frames, bool still, int black_frame = -1) {
  const PinholeCamera cam(376, 240, 229.0, 229.0, 187.5, 119.5);
  const testing::TestRoom room;
  const int64_t t0 = kT0;
  std::ostringstream csv;
  csv << "#timestamp [ns],filename\n";
  std::filesystem::create_directories(dir.Path("seq/mav0/cam0/data"));
  for (int k = 0; k < frames; ++k) {
    const int64_t t = t0 + k * 50'000'000LL;
    cv::Mat img8;
    (k == black_frame ? cv::Mat(240, 376, CV_32F, cv::Scalar(0)) : room.Render(cam, Pose(still ? 0 : k)))
        .convertTo(img8, CV_8U);
    EXPECT_TRUE(cv::imwrite(dir.Path("seq/mav0/cam0/data/" + std::to_string(t) + ".png"), img8));
    csv << t << "," << t << ".png\n";
  }
  dir.Write("seq/mav0/cam0/data.csv", csv.str());
  dir.Write("seq/mav0/cam0/sensor.yaml",
            "%YAML:1.0\nsensor_type: camera\ncomment: rendered test room\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
            "rate_hz: 20\nresolution: [376, 240]\ncamera_model: pinhole\n"
            "intrinsics: [229.0, 229.0, 187.5, 119.5]\ndistortion_model: radial-tangential\n"
            "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n");
  return dir.Write("vo.yaml",
                   "vo: {pyramid_levels: 4, candidates_per_keyframe: 800}\ntracker: {num_levels: 4}\n"
                   "initializer: {num_levels: 3, num_points: 800}\nselector: {target_points: 800}\n");
}

// imu0/data.csv at rest (gravity only) at 200 Hz over `frames` images; row `nan_row` (if >= 0)
// has a NaN gyro value.
inline void WriteStaticImu(TempDir& dir, int frames, int nan_row = -1) {
  std::ostringstream imu;
  imu << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
         "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  for (int k = 0; k <= 10 * frames; ++k) {
    imu << (kT0 + k * 5'000'000LL) << (k == nan_row ? ",nan,0,0,0,0,9.81\n" : ",0,0,0,0,0,9.81\n");
  }
  std::filesystem::create_directories(dir.Path("seq/mav0/imu0"));
  dir.Write("seq/mav0/imu0/data.csv", imu.str());
}

// The rendered poses of WriteRoomSequence's frames as a TUM file `dir`/gt.txt (body = camera).
inline std::string WriteRoomGroundTruth(TempDir& dir, int frames) {
  std::ostringstream gt;
  gt.precision(17);
  for (int k = 0; k < frames; ++k) {
    const SE3 T = Pose(k);
    const Eigen::Quaterniond q = T.rotation().quaternion();
    gt << 1e-9 * static_cast<double>(kT0 + k * 50'000'000LL) << " " << T.translation().x() << " "
       << T.translation().y() << " " << T.translation().z() << " " << q.x() << " " << q.y() << " " << q.z() << " "
       << q.w() << "\n";
  }
  return dir.Write("gt.txt", gt.str());
}

}  // namespace dvio::testing
