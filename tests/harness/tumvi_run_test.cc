// A TUM-VI-style folder end to end with the real programs: `dvio synth --camera
// equidistant` renders a Kannala-Brandt fisheye sequence written the TUM-VI way (Kalibr
// camchain-imucam.yaml + imu.yaml, mocap0 ground truth, no sensor.yaml); `dvio run` refuses
// it without --calib and names the flag, runs it with --calib/--imu-calib through the
// equidistant camera model and undistortion, and `dvio bench` evaluates it against
// mocap0/data.csv (Sim(3), the run being monocular VO). Needs DVIO_BIN_DIR (ctest).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

namespace fs = std::filesystem;

TEST(TumViStyle, KalibrCalibEquidistantCameraAndMocapGroundTruth) {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string dvio = std::string(bin ? bin : "") + "/dvio";
  if (!bin || !fs::exists(dvio)) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  std::string out;
  const std::string seq = dir.Path("data/room_fisheye");
  ASSERT_EQ(RunShell(dvio + " synth --camera equidistant --camera-width 256 --camera-height 256 --start 3 --duration 2.5 "
                         "--threads 2 --out '" + seq + "'",
                  &out),
            0)
      << out;
  for (const char* f : {"camchain-imucam.yaml", "imu.yaml", "mav0/mocap0/data.csv", "mav0/imu0/data.csv"}) {
    EXPECT_TRUE(fs::exists(seq + "/" + f)) << f;
  }
  EXPECT_FALSE(fs::exists(seq + "/mav0/cam0/sensor.yaml"));
  EXPECT_FALSE(fs::exists(seq + "/mav0/state_groundtruth_estimate0"));
  // Without --calib: a clear refusal that names the flag.
  EXPECT_NE(RunShell(dvio + " run --dataset '" + seq + "' --out '" + dir.Path("nocalib") + "' --no-progress", &out), 0);
  EXPECT_NE(out.find("--calib"), std::string::npos) << out;
  const std::string calib = " --calib '" + seq + "/camchain-imucam.yaml' --imu-calib '" + seq + "/imu.yaml'";
  ASSERT_EQ(RunShell(dvio + " run --dataset '" + seq + "' --out '" + dir.Path("run") + "' --no-progress --width 320 "
                         "--height 240" + calib,
                  &out),
            0)
      << out;
  EXPECT_NE(out.find("camera pinhole-equi"), std::string::npos) << out;
  EXPECT_NE(out.find("initializations: 1"), std::string::npos) << out;
  // dvio bench finds mocap0/data.csv and aligns the VO run in Sim(3).
  ASSERT_EQ(RunShell(dvio + " bench --dataset '" + seq + "' --no-progress --no-plots --out '" + dir.Path("bench") +
                      "' --run-arg=--width=320 --run-arg=--height=240 --run-arg=--no-progress --run-arg=--mode=vo" +
                      " --run-arg=--calib --run-arg='" + seq + "/camchain-imucam.yaml'",
                  &out),
            0)
      << out;
  std::ifstream csv(dir.Path("bench/bench.csv"));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_NE(row.find("room_fisheye,default,1,ok,sim3,"), std::string::npos) << header << "\n" << row;
  // ATE [% of path] is the last column: under 3 % of the ~1.2 m path.
  const double pct = std::stod(row.substr(row.find_last_of(',') + 1));
  EXPECT_LT(pct, 3.0) << row;
}

}  // namespace
}  // namespace dvio
