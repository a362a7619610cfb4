// The written ASL folder: layout, read back with dvio's own io readers, IMU integration
// from the written files, determinism per seed, and bad input (gaps, too few poses, a
// start outside the trajectory, an unwritable folder) leaving no folder behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <opencv2/imgcodecs.hpp>

#include "dvio/io/calibration.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "dvio/synth/sequence.h"
#include "tests/support/test_data.h"

namespace dvio::synth {
namespace {
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("dvio_synth_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

SequenceOptions Short(double duration_s = 0.5) {
  SequenceOptions options;
  options.duration_s = duration_s;
  options.noise = false;
  return options;
}

TEST(Sequence, WritesACompleteAslFolderThatReadsBack) {
  const fs::path dir = TempDir("layout");
  SequenceOptions options = Short(0.5);
  options.write_depth = true;
  const SequenceReport report = GenerateSequence(options, dir.string());
  const fs::path mav0 = dir / "mav0";
  EXPECT_EQ(report.mav0_path, mav0.string());
  EXPECT_EQ(report.num_frames, 10);  // [0, 0.5) s at 20 Hz
  EXPECT_EQ(report.num_imu, 101);    // [0, 0.5] s at 200 Hz
  for (const char* file : {"body.yaml", "cam0/data.csv", "cam0/sensor.yaml", "imu0/data.csv",
                           "imu0/sensor.yaml", "state_groundtruth_estimate0/data.csv",
                           "synth_options.yaml", "cam0/vignette.png", "cam0/exposure.csv"}) {
    EXPECT_TRUE(fs::exists(mav0 / file)) << file;
  }
  EXPECT_FALSE(fs::exists(dir / "mav0.partial"));

  // Images: EuRoC names, size, 8-bit; depth maps alongside.
  std::ifstream csv(mav0 / "cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "#timestamp [ns],filename");
  int frames = 0;
  while (std::getline(csv, line)) {
    const std::string stamp = line.substr(0, line.find(','));
    EXPECT_EQ(line, stamp + "," + stamp + ".png");
    const cv::Mat image = cv::imread((mav0 / "cam0/data" / (stamp + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << stamp;
    EXPECT_EQ(image.cols, 752);
    EXPECT_EQ(image.rows, 480);
    EXPECT_EQ(image.type(), CV_8UC1);
    EXPECT_TRUE(fs::exists(mav0 / "depth0/data" / (stamp + ".png")));
    ++frames;
  }
  EXPECT_EQ(frames, 10);

  // Calibration reads back as EuRoC's cam0.
  const CameraCalibration cam = LoadEurocCameraYaml((mav0 / "cam0/sensor.yaml").string());
  EXPECT_EQ(cam.width, 752);
  EXPECT_EQ(cam.height, 480);
  EXPECT_NEAR(cam.intrinsics[0], 458.654, 1e-9);
  EXPECT_NEAR(cam.distortion[0], -0.28340811, 1e-12);
  EXPECT_LT((cam.T_b_c.translation() - EuRoCCam0ToBody().translation()).norm(), 1e-9);
  const ImuNoise noise = LoadEurocImuNoise((mav0 / "imu0/sensor.yaml").string());
  EXPECT_DOUBLE_EQ(noise.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(noise.rate_hz, 200.0);

  // IMU and ground truth at the same 200 Hz stamps; noise off: zero biases.
  const std::vector<ImuSample> imu = ReadImuCsv((mav0 / "imu0/data.csv").string());
  const Trajectory gt = ReadTrajectory((mav0 / "state_groundtruth_estimate0/data.csv").string());
  ASSERT_EQ(imu.size(), 101u);
  ASSERT_EQ(gt.states.size(), 101u);
  EXPECT_EQ(gt.format, TrajectoryFormat::kAslGroundTruth);
  EXPECT_TRUE(gt.HasVelocityAndBiases());
  for (size_t k = 0; k < imu.size(); ++k) {
    EXPECT_EQ(imu[k].t_ns, gt.states[k].t_ns);
    EXPECT_EQ(imu[k].t_ns - imu.front().t_ns, static_cast<int64_t>(k) * 5'000'000);
    EXPECT_EQ(gt.states[k].gyro_bias_rad_s->norm(), 0.0);
  }
  // At rest on the floor at the start: specific force is +g along world z, seen in body.
  const Eigen::Vector3d f_w = gt.states[0].T_w_b.rotation() * imu[0].accel_m_s2;
  EXPECT_NEAR(f_w.z(), 9.81, 1e-4);

  // Options written next to the data load back.
  SequenceOptions reloaded;
  LoadSequenceOptions((mav0 / "synth_options.yaml").string(), &reloaded);
  EXPECT_EQ(reloaded.duration_s, 0.5);
  EXPECT_FALSE(reloaded.noise);
  EXPECT_EQ(reloaded.render.edge_supersampling, options.render.edge_supersampling);

  // A second run into the same folder refuses to overwrite.
  EXPECT_THROW(GenerateSequence(options, dir.string()), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Sequence, SameSeedSameImagesOtherSeedOtherNoise) {
  const fs::path a = TempDir("seed_a"), b = TempDir("seed_b"), c = TempDir("seed_c");
  SequenceOptions options = Short(0.1);
  options.noise = true;
  options.seed = 11;
  GenerateSequence(options, a.string());
  options.num_threads = 1;
  GenerateSequence(options, b.string());
  options.seed = 12;
  GenerateSequence(options, c.string());
  const std::string name = [&] {
    for (const auto& entry : fs::directory_iterator(a / "mav0/cam0/data")) return entry.path().filename().string();
    return std::string();
  }();
  const cv::Mat ia = cv::imread((a / "mav0/cam0/data" / name).string(), cv::IMREAD_UNCHANGED);
  const cv::Mat ib = cv::imread((b / "mav0/cam0/data" / name).string(), cv::IMREAD_UNCHANGED);
  const cv::Mat ic = cv::imread((c / "mav0/cam0/data" / name).string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(ia, ic, cv::NORM_L1), 0.0);
  const auto imu_a = ReadImuCsv((a / "mav0/imu0/data.csv").string());
  const auto imu_c = ReadImuCsv((c / "mav0/imu0/data.csv").string());
  EXPECT_NE(imu_a[3].accel_m_s2, imu_c[3].accel_m_s2);
  for (const auto& dir : {a, b, c}) fs::remove_all(dir);
}

void WriteTum(const fs::path& path, const std::vector<int64_t>& stamps_us) {
  std::ofstream out(path);
  out << "# timestamp tx ty tz qx qy qz qw\n";
  for (size_t k = 0; k < stamps_us.size(); ++k) {
    out << stamps_us[k] / 1000000 << "." << std::setw(6) << std::setfill('0') << stamps_us[k] % 1000000
        << " " << 0.001 * k << " 0 1 0 0 0 1\n";
  }
}

std::string ErrorOf(const SequenceOptions& options, const fs::path& dir) {
  try {
    GenerateSequence(options, dir.string());
  } catch (const std::runtime_error& e) {
    EXPECT_FALSE(fs::exists(dir / "mav0")) << "a failed run left mav0 behind";
    EXPECT_FALSE(fs::exists(dir / "mav0.partial")) << "a failed run left mav0.partial behind";
    if (dir.filename() == "out") {
      EXPECT_FALSE(fs::exists(dir)) << "a failed run left its new folder";
    }
    return e.what();
  }
  return "no error";
}

TEST(Sequence, UnknownCameraModelIsAnErrorAtLoad) {
  // tests/fuzz/synth_options_fuzz: a model string with '"' and '#' loaded, was written into
  // options.yaml and did not read back; an unknown model is an error at load, with the line.
  SequenceOptions options;
  std::istringstream bad("seed: 2\ncamera:\n  model: \"e\\x7f \\\"#\"\n");
  try {
    LoadSequenceOptions(bad, "synth.yaml", &options);
    ADD_FAILURE() << "unknown camera model accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("synth.yaml:3: key 'camera.model'"), std::string::npos) << e.what();
  }
  std::istringstream ok("camera:\n  model: equidistant\n");
  LoadSequenceOptions(ok, "synth.yaml", &options);
  EXPECT_EQ(options.camera.model, "equidistant");
}

TEST(Sequence, BadInputIsAClearErrorAndLeavesNoFolder) {
  const fs::path dir = TempDir("bad");
  fs::create_directories(dir);
  std::vector<int64_t> stamps;
  for (int k = 0; k < 2000; ++k) stamps.push_back(1'000'000'000'000LL + k * 5000 + (k >= 1000 ? 400000 : 0));
  WriteTum(dir / "gap.txt", stamps);
  WriteTum(dir / "few.txt", {1'000'000'000'000LL, 1'000'000'005'000LL, 1'000'000'010'000LL});
  stamps.resize(800);
  WriteTum(dir / "ok.txt", stamps);

  SequenceOptions options = Short(0.0);
  options.trajectory_path = (dir / "gap.txt").string();
  EXPECT_NE(ErrorOf(options, dir / "out").find("gap.txt: gap of 0.405"), std::string::npos)
      << ErrorOf(options, dir / "out");
  options.trajectory_path = (dir / "few.txt").string();
  EXPECT_NE(ErrorOf(options, dir / "out").find("only 3 poses"), std::string::npos);
  options.trajectory_path = (dir / "ok.txt").string();
  options.start_s = 100.0;
  EXPECT_NE(ErrorOf(options, dir / "out").find("--start 100"), std::string::npos);
  options.start_s = 1.0;
  options.duration_s = 10.0;  // ends after the trajectory
  EXPECT_NE(ErrorOf(options, dir / "out").find("outside the trajectory"), std::string::npos);
  options.trajectory_path = (dir / "missing.txt").string();
  EXPECT_NE(ErrorOf(options, dir / "out").find("missing.txt"), std::string::npos);
  // Unwritable: the output "folder" is an existing file.
  std::ofstream(dir / "a_file") << "x";
  EXPECT_NE(ErrorOf(Short(0.1), dir / "a_file").find("cannot create output folder"), std::string::npos);
  // A trajectory outside the room.
  std::ofstream far(dir / "far.txt");
  far << std::setprecision(12);
  for (int k = 0; k < 400; ++k) far << 1000 + k * 0.005 << " 50 50 1 0 0 0 1\n";
  far.close();
  options = Short(0.0);
  options.trajectory_path = (dir / "far.txt").string();
  EXPECT_NE(ErrorOf(options, dir / "out").find("leaves the room scene"), std::string::npos)
      << ErrorOf(options, dir / "out");
  fs::remove_all(dir);
}

// --real-imu: the real samples of the span, bit for bit, frames on every 10th of them (as
// EuRoC's trigger), the ground truth's own biases; a span the IMU does not cover and a gap
// are clear errors. Real V1_02 IMU + EuRoC's ASL ground truth (with biases).
TEST(Sequence, RealImuReplacesTheSimulatedOneInTheSpan) {
  DVIO_REQUIRE_DATA(imu_path, "euroc/V1_02_medium_imu_excerpt/mav0/imu0/data.csv");
  DVIO_REQUIRE_DATA(gt_path, "euroc/groundtruth/V1_02_medium.csv");
  const fs::path dir = TempDir("real_imu");
  SequenceOptions options;
  options.trajectory_path = gt_path;
  options.real_imu_path = imu_path;
  options.start_s = 2.0;
  options.duration_s = 0.6;
  options.camera.downscale = 4;
  options.num_threads = 1;
  const SequenceReport report = GenerateSequence(options, dir.string());
  const fs::path mav0 = dir / "mav0";
  const std::vector<ImuSample> real = ReadImuCsv(imu_path);
  const std::vector<ImuSample> written = ReadImuCsv((mav0 / "imu0/data.csv").string());
  const Trajectory source = ReadTrajectory(gt_path);
  const int64_t begin = source.states.front().t_ns + 2'000'000'000LL;
  const int64_t end = begin + 600'000'000LL;
  std::vector<ImuSample> expected;
  for (const ImuSample& s : real) {
    if (s.t_ns >= begin && s.t_ns <= end) expected.push_back(s);
  }
  ASSERT_GT(expected.size(), 100u);
  ASSERT_EQ(written.size(), expected.size());
  EXPECT_EQ(report.num_imu, static_cast<int>(expected.size()));
  for (size_t k = 0; k < written.size(); ++k) {
    EXPECT_EQ(written[k].t_ns, expected[k].t_ns);
    EXPECT_EQ(written[k].gyro_rad_s, expected[k].gyro_rad_s) << k;
    EXPECT_EQ(written[k].accel_m_s2, expected[k].accel_m_s2) << k;
  }
  // Frames: every 10th real sample from the first.
  std::ifstream csv(mav0 / "cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  size_t frames = 0;
  while (std::getline(csv, line)) {
    ASSERT_LT(10 * frames, expected.size());
    EXPECT_EQ(std::stoll(line.substr(0, line.find(','))), expected[10 * frames].t_ns);
    ++frames;
  }
  EXPECT_EQ(frames, 12u);  // 0.6 s at 20 Hz
  // Ground truth: the source's biases at each sample (its 200 Hz rows hold over 5 ms).
  const Trajectory gt = ReadTrajectory((mav0 / "state_groundtruth_estimate0/data.csv").string());
  ASSERT_TRUE(gt.HasVelocityAndBiases());
  ASSERT_EQ(gt.states.size(), expected.size());
  for (size_t k = 0; k < gt.states.size(); k += 17) {
    auto at = std::upper_bound(source.states.begin(), source.states.end(), gt.states[k].t_ns,
                               [](int64_t t, const TrajectoryState& s) { return t < s.t_ns; });
    ASSERT_NE(at, source.states.begin());
    --at;
    EXPECT_LT((*gt.states[k].gyro_bias_rad_s - *at->gyro_bias_rad_s).norm(), 1e-12) << k;
    EXPECT_LT((*gt.states[k].accel_bias_m_s2 - *at->accel_bias_m_s2).norm(), 1e-12) << k;
  }
  SequenceOptions reloaded;
  LoadSequenceOptions((mav0 / "synth_options.yaml").string(), &reloaded);
  EXPECT_EQ(reloaded.real_imu_path, imu_path);
  fs::remove_all(dir);

  // A span the 40 s excerpt does not cover; a gap; the built-in flight.
  options.start_s = 60.0;
  std::string error = ErrorOf(options, dir / "out");
  EXPECT_NE(error.find("does not cover the rendered span"), std::string::npos) << error;
  fs::create_directories(dir);
  {
    std::ofstream gap(dir / "gap.csv");
    gap << "#timestamp [ns],w x,w y,w z,a x,a y,a z\n";
    for (size_t k = 0; k < real.size(); ++k) {
      if (k == 700) continue;  // 3.5 s after the excerpt's start: inside [2, 2.6] s of the gt
      gap << real[k].t_ns << ",0,0,0,0,0,9.81\n";
    }
  }
  options.start_s = 2.0;
  options.real_imu_path = (dir / "gap.csv").string();
  error = ErrorOf(options, dir / "out");
  EXPECT_NE(error.find("sample interval at t = " + std::to_string(real[701].t_ns)), std::string::npos) << error;
  options.trajectory_path.clear();
  error = ErrorOf(options, dir / "out");
  EXPECT_NE(error.find("needs a ground-truth trajectory"), std::string::npos) << error;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dvio::synth
