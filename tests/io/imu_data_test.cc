// EuRoC IMU csv reader: real data, round trip, and every bad-input case of issues 3/4.
#include "dvio/io/imu_data.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

const char* kHeader = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                      "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

std::string Rows(const std::string& body) { return std::string(kHeader) + body; }

TEST(ImuCsv, ReadsRealV101Stream) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_01_easy_head/mav0/imu0/data.csv");
  ReadReport report;
  const auto samples = ReadImuCsv(path, {}, &report);
  EXPECT_GT(samples.size(), 29000u);  // 145 s at 200 Hz
  EXPECT_EQ(report.rows_skipped, 0);
  EXPECT_EQ(samples.front().t_ns, 1403715273262142976LL);
  EXPECT_DOUBLE_EQ(samples.front().gyro_rad_s.x(), -0.0020943951023931952);
  EXPECT_DOUBLE_EQ(samples.front().accel_m_s2.z(), -3.6938381666666662);
  EXPECT_EQ(samples.back().t_ns, 1403715418857143040LL);
}

TEST(ImuCsv, ReadsRealV102Excerpt) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_02_medium_imu_excerpt/mav0/imu0/data.csv");
  const auto samples = ReadImuCsv(path);
  EXPECT_NEAR((samples.back().t_ns - samples.front().t_ns) * 1e-9, 40.0, 0.5);
}

TEST(ImuCsv, WriteReadRoundTripIsExact) {
  testing::TempDir dir;
  std::vector<ImuSample> samples(3);
  for (int i = 0; i < 3; ++i) {
    samples[i].t_ns = 1403715273262142976LL + i * 5000000LL;
    samples[i].gyro_rad_s = Eigen::Vector3d(0.1 * i, -1.0 / 3.0, 1e-300);
    samples[i].accel_m_s2 = Eigen::Vector3d(9.80665, std::acos(-1.0), -2.0 / 7.0);
  }
  WriteImuCsv(dir.Path("imu.csv"), samples);
  const auto back = ReadImuCsv(dir.Path("imu.csv"));
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].t_ns, samples[i].t_ns);
    EXPECT_EQ(back[i].gyro_rad_s, samples[i].gyro_rad_s);
    EXPECT_EQ(back[i].accel_m_s2, samples[i].accel_m_s2);
  }
}

TEST(ImuCsv, MissingFile) {
  testing::TempDir dir;
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(dir.Path("missing.csv")), "missing.csv", "cannot open");
}

TEST(ImuCsv, EmptyFile) {
  testing::TempDir dir;
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(dir.Write("e.csv", kHeader)), "e.csv", "no IMU samples");
}

TEST(ImuCsv, MalformedRowNamesLine) {
  testing::TempDir dir;
  const std::string p = dir.Write("m.csv", Rows("100,0,0,0,0,0,9.8\n200,0,0,x,0,0,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(p), "m.csv:3:", "'x' is not a number");
  const std::string q = dir.Write("c.csv", Rows("100,0,0,0,0,0,9.8\n200,0,0,0,0,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(q), "c.csv:3:", "expected 7");
}

TEST(ImuCsv, SpreadsheetMangledTimestamp) {
  testing::TempDir dir;
  const std::string p = dir.Write("s.csv", Rows("1403636579758555392,0,0,0,0,0,9.8\n"
                                                "1.40363657975856E+018,0,0,0,0,0,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(p), "s.csv:3:", "floating-point notation");
}

TEST(ImuCsv, TrailingJunkRowErrorOrLoggedSkip) {
  testing::TempDir dir;
  const std::string p = dir.Write("j.csv", Rows("100,0,0,0,0,0,9.8\n200,0,0,0,0,0,9.8\n,,,,,,\nTotal rows: 2\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(p), "j.csv:4:");
  ImuReadOptions options;
  options.malformed = RowPolicy::kSkip;
  std::vector<std::string> logged;
  options.warn = [&](const std::string& m) { logged.push_back(m); };
  ReadReport report;
  const auto samples = ReadImuCsv(p, options, &report);
  EXPECT_EQ(samples.size(), 2u);
  EXPECT_EQ(report.rows_skipped, 2);
  ASSERT_EQ(logged.size(), 2u);
  EXPECT_NE(logged[0].find("j.csv:4:"), std::string::npos) << logged[0];
  EXPECT_NE(logged[1].find("j.csv:5:"), std::string::npos) << logged[1];
}

TEST(ImuCsv, NonFiniteValues) {
  testing::TempDir dir;
  const std::string p = dir.Write("n.csv", Rows("100,0,0,0,0,0,9.8\n200,nan,0,0,0,0,9.8\n300,0,0,0,0,inf,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(p), "n.csv:3:", "non-finite", "t_ns 200");
  ImuReadOptions options;
  options.non_finite = RowPolicy::kSkip;
  options.warn = [](const std::string&) {};
  ReadReport report;
  EXPECT_EQ(ReadImuCsv(p, options, &report).size(), 1u);
  EXPECT_EQ(report.rows_skipped, 2);
}

TEST(ImuCsv, DuplicateAndDecreasingTimestamps) {
  testing::TempDir dir;
  const std::string dup = dir.Write("d.csv", Rows("100,0,0,0,0,0,9.8\n100,0,0,0,0,0,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(dup), "d.csv:3:", "duplicate timestamp 100");
  const std::string dec = dir.Write("r.csv", Rows("100,0,0,0,0,0,9.8\n300,0,0,0,0,0,9.8\n200,0,0,0,0,0,9.8\n"));
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(dec), "r.csv:4:", "decreasing timestamp 200");
  ImuReadOptions options;
  options.non_monotonic = RowPolicy::kSkip;
  options.warn = [](const std::string&) {};
  const auto samples = ReadImuCsv(dec, options);
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[1].t_ns, 300);
}

TEST(ImuCsv, GapLongerThanLimit) {
  testing::TempDir dir;
  const std::string p = dir.Write("g.csv", Rows("0,0,0,0,0,0,9.8\n5000000,0,0,0,0,0,9.8\n105000000,0,0,0,0,0,9.8\n"));
  EXPECT_EQ(ReadImuCsv(p).size(), 3u);  // no limit by default
  ImuReadOptions options;
  options.max_gap_ns = 50000000;
  DVIO_EXPECT_THROW_WITH(ReadImuCsv(p, options), "g.csv:4:", "gap of 100000000 ns");
}

}  // namespace
}  // namespace dvio
