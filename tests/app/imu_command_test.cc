// `dvio imu` as a program (issue 19): a span the data does not cover is an error, or with
// --allow-short-span a warning and a `span_shortened:` line; a covered span has neither.
// Runs through ctest (DVIO_BIN_DIR); skipped otherwise.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

class ImuCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* bin = std::getenv("DVIO_BIN_DIR");
    dvio_ = std::string(bin ? bin : "") + "/dvio";
    if (!bin || !std::filesystem::exists(dvio_)) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
    // 10 s at rest: IMU at 200 Hz measuring gravity, ground truth (TUM, identity) at 100 Hz.
    std::ostringstream imu, gt;
    imu << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
           "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
    for (int k = 0; k <= 2000; ++k) imu << (t0_ + k * 5'000'000LL) << ",0,0,0,0,0,9.81\n";
    for (int k = 0; k <= 1000; ++k) {
      char line[96];
      std::snprintf(line, sizeof line, "%.2f 0 0 0 0 0 0 1\n", 1000.0 + 0.01 * k);
      gt << line;
    }
    imu_ = dir_.Write("imu.csv", imu.str());
    gt_ = dir_.Write("gt.txt", gt.str());
  }
  std::string Command(double from_offset_s, double duration_s, const std::string& extra = "") const {
    return dvio_ + " imu --imu " + imu_ + " --gt " + gt_ + " --from " +
           std::to_string(t0_ + static_cast<int64_t>(from_offset_s * 1e9)) + " --duration " +
           std::to_string(duration_s) + " " + extra;
  }

  const int64_t t0_ = 1'000'000'000'000LL;  // 1000 s
  testing::TempDir dir_;
  std::string dvio_, imu_, gt_;
};

TEST_F(ImuCommandTest, CoveredSpanHasNoWarning) {
  std::string out;
  ASSERT_EQ(RunShell(Command(2.0, 2.0), &out), 0) << out;
  EXPECT_EQ(out.find("span_shortened"), std::string::npos) << out;
  EXPECT_NE(out.find("duration_s: 2.0"), std::string::npos) << out;
  EXPECT_EQ(LastLine(out).rfind("position_error_m: ", 0), 0u) << out;
}

TEST_F(ImuCommandTest, SpanBeyondTheDataIsAnError) {
  std::string out;
  EXPECT_EQ(RunShell(Command(9.5, 2.0), &out), 1) << out;
  EXPECT_NE(out.find("not the 2.0"), std::string::npos) << out;
  EXPECT_NE(out.find("--allow-short-span"), std::string::npos) << out;
  EXPECT_EQ(out.find("position_error_m"), std::string::npos) << out;
}

TEST_F(ImuCommandTest, AllowShortSpanWarnsAndSaysSo) {
  std::string out;
  ASSERT_EQ(RunShell(Command(9.5, 2.0, "--allow-short-span"), &out), 0) << out;
  EXPECT_NE(out.find("warning: imu: the data covers 0.5"), std::string::npos) << out;
  EXPECT_NE(out.find("span_shortened: "), std::string::npos) << out;
  EXPECT_EQ(LastLine(out).rfind("position_error_m: ", 0), 0u) << out;
}

}  // namespace
}  // namespace dvio
