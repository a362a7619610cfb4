// EuRoC ROS1 bags through Debian's librosbag-storage-dev: a rendered sequence (a TUM-VI-like
// fisheye folder, so a Kalibr camchain exists) is written to a bag by `dvio convert
// --to-bag` (the same library), read back by `dvio convert --bag` and compared with the ASL
// folder frame by frame (stamps, every pixel, every IMU value, the ground-truth poses), read
// message by message with RosbagReader, and run directly (`dvio run --dataset X.bag --calib`)
// to the same trajectory as the ASL folder gives. Bad bags are refused by name.
#include "dvio/io/rosbag.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "dvio/io/euroc_dataset.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Rosbag, RoundTripAgainstTheAslFolderFrameByFrameAndDirectRun) {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string dvio = std::string(bin ? bin : "") + "/dvio";
  if (!bin || !fs::exists(dvio)) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  std::string out;
  const std::string seq = dir.Path("seq");
  ASSERT_EQ(RunShell(dvio + " synth --camera equidistant --camera-width 256 --camera-height 256 --start 3 --duration 2.5 "
                         "--threads 2 --out '" + seq + "'",
                  &out),
            0)
      << out;
  // The synthetic folder's ground truth is mocap0; the bag carries it on /ground_truth/pose.
  const std::string bag = dir.Path("seq.bag");
  ASSERT_EQ(RunShell(dvio + " convert --dataset '" + seq + "' --to-bag '" + bag + "'", &out), 0) << out;
  EXPECT_NE(out.find("images: 50"), std::string::npos) << out;
  ASSERT_EQ(RunShell(dvio + " convert --bag '" + bag + "' --out '" + dir.Path("back") + "'", &out), 0) << out;

  const EurocDataset a(seq), b(dir.Path("back"));
  const auto& ia = a.Images("cam0");
  const auto& ib = b.Images("cam0");
  ASSERT_EQ(ia.size(), 50u);
  ASSERT_EQ(ib.size(), ia.size());
  for (size_t k = 0; k < ia.size(); ++k) {
    ASSERT_EQ(ia[k].t_ns, ib[k].t_ns) << k;
    const cv::Mat pa = cv::imread(ia[k].path, cv::IMREAD_UNCHANGED), pb = cv::imread(ib[k].path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(pa.size(), pb.size()) << k;
    ASSERT_EQ(cv::norm(pa, pb, cv::NORM_INF), 0.0) << "frame " << k << " differs";
  }
  ASSERT_EQ(a.imu().size(), b.imu().size());
  for (size_t k = 0; k < a.imu().size(); ++k) {
    ASSERT_EQ(a.imu()[k].t_ns, b.imu()[k].t_ns) << k;
    ASSERT_EQ(a.imu()[k].gyro_rad_s, b.imu()[k].gyro_rad_s) << k;  // doubles travel bit for bit
    ASSERT_EQ(a.imu()[k].accel_m_s2, b.imu()[k].accel_m_s2) << k;
  }
  ASSERT_TRUE(a.ground_truth().has_value());
  ASSERT_TRUE(b.ground_truth().has_value());
  ASSERT_EQ(a.ground_truth()->states.size(), b.ground_truth()->states.size());
  for (size_t k = 0; k < a.ground_truth()->states.size(); ++k) {
    const SE3& ga = a.ground_truth()->states[k].T_w_b;
    const SE3& gb = b.ground_truth()->states[k].T_w_b;
    ASSERT_LT((ga.translation() - gb.translation()).norm(), 1e-12) << k;
    ASSERT_LT((ga.rotation().matrix() - gb.rotation().matrix()).norm(), 1e-9) << k;  // ASL csv digits
  }

  // The reader on its own: counts from the index, messages in order, images decoded.
  RosbagReader reader(bag);
  EXPECT_EQ(reader.num_images(), 50u);
  EXPECT_EQ(reader.num_imu(), a.imu().size());
  EXPECT_EQ(reader.ground_truth_topic(), "/ground_truth/pose");
  RosbagMessage m;
  size_t images = 0;
  int64_t last = 0;
  while (reader.Next(&m)) {
    EXPECT_GE(m.t_ns, last) << m.origin;
    last = m.t_ns;
    if (m.kind == RosbagMessage::Kind::kImage) {
      EXPECT_EQ(m.image.type(), CV_8UC1);
      EXPECT_EQ(m.t_ns, ia[images].t_ns);
      ++images;
    }
  }
  EXPECT_EQ(images, 50u);

  // dvio run straight from the bag gives the trajectory the ASL folder gives.
  // (--no-auto-vignette: the folder's cam0/vignette.png is not in the bag.)
  const std::string calib =
      " --calib '" + seq + "/camchain-imucam.yaml' --width 320 --height 240 --no-progress --no-auto-vignette";
  ASSERT_EQ(RunShell(dvio + " run --dataset '" + seq + "' --out '" + dir.Path("run_asl") + "'" + calib, &out), 0) << out;
  ASSERT_EQ(RunShell(dvio + " run --dataset '" + bag + "' --out '" + dir.Path("run_bag") + "'" + calib, &out), 0) << out;
  const std::string ta = ReadFile(dir.Path("run_asl/trajectory.txt")), tb = ReadFile(dir.Path("run_bag/trajectory.txt"));
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_TRUE(ta == tb) << "trajectories differ (" << ta.size() << " vs " << tb.size() << " bytes)";
  // dvio bench takes the bag too (ground truth from --gt-dir, matched by the bag's stem).
  fs::create_directories(dir.Path("gt"));
  fs::copy_file(seq + "/mav0/mocap0/data.csv", dir.Path("gt/seq.csv"));
  ASSERT_EQ(RunShell(dvio + " bench --dataset '" + bag + "' --gt-dir '" + dir.Path("gt") + "' --no-plots --no-progress "
                         "--out '" + dir.Path("bench") + "' --run-arg=--calib --run-arg='" + seq +
                         "/camchain-imucam.yaml' --run-arg=--width=320 --run-arg=--height=240 "
                         "--run-arg=--no-progress --run-arg=--no-auto-vignette --run-arg=--mode=vo",
                  &out),
            0)
      << out;
  std::ifstream csv(dir.Path("bench/bench.csv"));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(row.rfind("seq,default,1,ok,sim3,50,", 0), 0u) << row;
  // Without calibration a bag is refused, naming the flag.
  EXPECT_NE(RunShell(dvio + " run --dataset '" + bag + "' --out '" + dir.Path("run_nocalib") + "'", &out), 0);
  EXPECT_NE(out.find("--calib"), std::string::npos) << out;
}

TEST(Rosbag, NotABagIsAParseErrorNamingTheFile) {
  testing::TempDir dir;
  const std::string path = dir.Write("x.bag", "#ROSBAG V2.0\nnot really");
  try {
    RosbagReader reader(path);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("x.bag"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RosbagReader(dir.Path("missing.bag")), ParseError);
}

}  // namespace
}  // namespace dvio
