// `dvio run --mode vo` as a program on a small rendered ASL folder with a black frame: the
// loss is reported in summary.yaml and log.txt, the run re-initializes, and trajectory.txt
// keeps the poses before the loss (issue 7, "tracking loss ... reported in the run's summary
// and log"); keyframes.txt holds every keyframe's final pose and map.ply each point's host
// and depth, consistent with it (issue 13). Runs through ctest (DVIO_BIN_DIR); skipped
// otherwise.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "tests/frontend/test_scene.h"
#include "tests/io/temp_files.h"

namespace dvio {
namespace {

namespace fs = std::filesystem;

SE3 Pose(int k) {
  const double t = 0.05 * k;
  return SE3(SO3::Exp(Eigen::Vector3d(0.03 * std::sin(0.7 * t), 0.15 * std::sin(0.4 * t), 0.02 * t)),
             Eigen::Vector3d(0.8 * std::sin(0.5 * t), 0.2 * std::sin(0.9 * t), 0.5 * std::sin(0.3 * t)));
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int RunProgram(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe)) *output += buffer;
  return pclose(pipe);
}

TEST(RunCommandTest, BlackFrameLossInSummaryAndLogTrajectoryKept) {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string dvio = std::string(bin ? bin : "") + "/dvio";
  if (!bin || !fs::exists(dvio)) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  const PinholeCamera cam(376, 240, 229.0, 229.0, 187.5, 119.5);
  const testing::TestRoom room;
  constexpr int kFrames = 80, kBlack = 40;
  const int64_t t0 = 1'000'000'000'000LL;
  std::ostringstream csv;
  csv << "#timestamp [ns],filename\n";
  fs::create_directories(dir.Path("seq/mav0/cam0/data"));
  for (int k = 0; k < kFrames; ++k) {
    const int64_t t = t0 + k * 50'000'000LL;
    cv::Mat img8;
    (k == kBlack ? cv::Mat(240, 376, CV_32F, cv::Scalar(0)) : room.Render(cam, Pose(k))).convertTo(img8, CV_8U);
    ASSERT_TRUE(cv::imwrite(dir.Path("seq/mav0/cam0/data/" + std::to_string(t) + ".png"), img8));
    csv << t << "," << t << ".png\n";
  }
  dir.Write("seq/mav0/cam0/data.csv", csv.str());
  dir.Write("seq/mav0/cam0/sensor.yaml",
            "%YAML:1.0\nsensor_type: camera\ncomment: rendered test room\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
            "rate_hz: 20\nresolution: [376, 240]\ncamera_model: pinhole\n"
            "intrinsics: [229.0, 229.0, 187.5, 119.5]\ndistortion_model: radial-tangential\n"
            "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n");
  const std::string config = dir.Write(
      "vo.yaml",
      "vo: {pyramid_levels: 4, candidates_per_keyframe: 800}\ntracker: {num_levels: 4}\n"
      "initializer: {num_levels: 3, num_points: 800}\nselector: {target_points: 800}\n");
  std::string out;
  ASSERT_EQ(RunProgram(dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --out '" + dir.Path("out") +
                    "' --width 376 --height 240 --config '" + config + "' --no-progress",
                &out),
            0)
      << out;
  const std::string summary = ReadAll(dir.Path("out/summary.yaml"));
  const std::string black_t = std::to_string(t0 + kBlack * 50'000'000LL);
  EXPECT_NE(summary.find("tracking_losses: 1"), std::string::npos) << summary;
  EXPECT_NE(summary.find("initializations: 2"), std::string::npos) << summary;
  EXPECT_NE(summary.find(black_t + ": tracking"), std::string::npos) << summary;
  const std::string log = ReadAll(dir.Path("out/log.txt"));
  EXPECT_NE(log.find("t_ns " + black_t), std::string::npos) << log;
  EXPECT_NE(log.find("lost"), std::string::npos) << log;
  // trajectory.txt: every frame before the black one, none at it, poses again after re-init.
  std::ifstream traj(dir.Path("out/trajectory.txt"));
  std::string line;
  int before = 0, at = 0, after = 0;
  while (std::getline(traj, line)) {
    if (line.empty() || line[0] == '#') continue;
    const double t_s = std::stod(line.substr(0, line.find(' ')));
    const double k = (t_s - 1e-9 * static_cast<double>(t0)) / 0.05;
    if (k < kBlack - 0.5) ++before;
    else if (k < kBlack + 0.5) ++at;
    else ++after;
  }
  EXPECT_EQ(before, kBlack);
  EXPECT_EQ(at, 0);
  EXPECT_GT(after, 0);

  // keyframes.txt: the final pose of every keyframe (as many as summary's count, at keyframe
  // frames of frames.csv), in id order; map.ply: each point's host (a keyframes.txt row) and
  // its depth in that host, consistent with the host's final pose (body = camera here).
  std::vector<std::pair<double, SE3>> kfs;
  std::ifstream kf_in(dir.Path("out/keyframes.txt"));
  while (std::getline(kf_in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream w(line);
    double t, x, y, z, qx, qy, qz, qw;
    w >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    kfs.emplace_back(t, SE3(SO3(Eigen::Quaterniond(qw, qx, qy, qz)), Eigen::Vector3d(x, y, z)));
  }
  EXPECT_NE(summary.find("keyframes: " + std::to_string(kfs.size()) + "\n"), std::string::npos) << summary;
  std::ifstream frames_csv(dir.Path("out/frames.csv"));
  std::getline(frames_csv, line);
  size_t keyframe_rows = 0;
  while (std::getline(frames_csv, line)) {  // t_ns,state,keyframe,...
    const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1);
    keyframe_rows += line.substr(c2 + 1, line.find(',', c2 + 1) - c2 - 1) == "1";
  }
  EXPECT_EQ(keyframe_rows, kfs.size());
  for (size_t i = 1; i < kfs.size(); ++i) EXPECT_LT(kfs[i - 1].first, kfs[i].first) << "keyframes in id order";
  std::ifstream ply(dir.Path("out/map.ply"));
  std::vector<std::string> properties;
  size_t vertices = 0;
  while (std::getline(ply, line) && line != "end_header") {
    std::istringstream w(line);
    std::string a, b, c;
    w >> a >> b >> c;
    if (a == "property") properties.push_back(c);
    if (a == "element") vertices = std::stoul(c);
  }
  ASSERT_EQ(properties, (std::vector<std::string>{"x", "y", "z", "red", "green", "blue", "host_keyframe", "depth"}));
  ASSERT_GT(vertices, 300u);
  size_t checked = 0, consistent = 0;
  while (std::getline(ply, line)) {
    std::istringstream w(line);
    double x, y, z, depth;
    int r, g, b, host;
    w >> x >> y >> z >> r >> g >> b >> host >> depth;
    ASSERT_GE(host, 0);
    ASSERT_LT(host, static_cast<int>(kfs.size()));
    ++checked;
    const double z_host = (kfs[host].second.inverse() * Eigen::Vector3d(x, y, z)).z();
    consistent += std::abs(z_host - depth) < 1e-4 * depth + 1e-6;
  }
  EXPECT_EQ(checked, vertices);
  EXPECT_EQ(consistent, checked) << "map depths agree with the final host poses";
}

}  // namespace
}  // namespace dvio
