// A small EuRoC ASL folder rendered from the frontend's test room (tests/frontend/
// test_scene.h): 376x240 pinhole, 20 Hz, identity camera-body extrinsics, for the vio
// System tests (seconds, not minutes).
#pragma once

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "tests/frontend/test_scene.h"
#include "tests/support/temp_dir.h"

namespace dvio::testing {

inline SE3 TestFlightPose(int k) {
  const double t = 0.05 * k;
  return SE3(SO3::Exp(Eigen::Vector3d(0.03 * std::sin(0.7 * t), 0.15 * std::sin(0.4 * t), 0.02 * t)),
             Eigen::Vector3d(0.8 * std::sin(0.5 * t), 0.2 * std::sin(0.9 * t), 0.5 * std::sin(0.3 * t)));
}

inline constexpr int64_t kTestT0 = 1'000'000'000'000LL;

// Writes DIR/seq/mav0/cam0 with `frames` images of TestFlightPose; returns the mav0 path.
inline std::string WriteTestRoomSequence(const TempDir& dir, int frames) {
  namespace fs = std::filesystem;
  const PinholeCamera cam(376, 240, 229.0, 229.0, 187.5, 119.5);
  const TestRoom room;
  std::ostringstream csv;
  csv << "#timestamp [ns],filename\n";
  fs::create_directories(dir.Path("seq/mav0/cam0/data"));
  for (int k = 0; k < frames; ++k) {
    const int64_t t = kTestT0 + k * 50'000'000LL;
    cv::Mat img8;
    room.Render(cam, TestFlightPose(k)).convertTo(img8, CV_8U);
    cv::imwrite(dir.Path("seq/mav0/cam0/data/" + std::to_string(t) + ".png"), img8);
    csv << t << "," << t << ".png\n";
  }
  dir.Write("seq/mav0/cam0/data.csv", csv.str());
  dir.Write("seq/mav0/cam0/sensor.yaml",
            "%YAML:1.0\nsensor_type: camera\ncomment: rendered test room\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
            "rate_hz: 20\nresolution: [376, 240]\ncamera_model: pinhole\n"
            "intrinsics: [229.0, 229.0, 187.5, 119.5]\ndistortion_model: radial-tangential\n"
            "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n");
  return dir.Path("seq/mav0");
}

}  // namespace dvio::testing
