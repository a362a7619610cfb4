// Trajectory readers/writers: format detection, real files, round trips, bad input.
#include "dvio/io/ground_truth.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(Trajectory, DetectsAndReadsTumGroundTruth) {
  DVIO_REQUIRE_DATA(path, "euroc/groundtruth/V1_01_easy.txt");
  EXPECT_EQ(DetectTrajectoryFormat(path), TrajectoryFormat::kTum);
  const Trajectory t = ReadTrajectory(path);
  EXPECT_GT(t.states.size(), 28000u);
  EXPECT_EQ(t.states.front().t_ns, 1403715274302140000LL);
  EXPECT_NEAR(t.states.front().T_w_b.translation().x(), 0.878612, 1e-15);
  // TUM order is qx qy qz qw.
  EXPECT_NEAR(t.states.front().T_w_b.rotation().quaternion().w(), 0.060514, 1e-5);
  EXPECT_FALSE(t.HasVelocityAndBiases());
}

TEST(Trajectory, DetectsAndReadsAslGroundTruth) {
  DVIO_REQUIRE_DATA(path, "euroc/V1_02_medium_imu_excerpt/mav0/gt0/data.csv");
  EXPECT_EQ(DetectTrajectoryFormat(path), TrajectoryFormat::kAslGroundTruth);
  const Trajectory t = ReadTrajectory(path);
  EXPECT_TRUE(t.HasVelocityAndBiases());
  const TrajectoryState& s = t.states.front();
  EXPECT_EQ(s.t_ns, 1403715524922140000LL);
  EXPECT_NEAR(s.T_w_b.rotation().quaternion().w(), 0.161869, 1e-5);  // ASL order is wxyz
  EXPECT_DOUBLE_EQ((*s.v_w_b).x(), -0.006748);
  EXPECT_DOUBLE_EQ((*s.gyro_bias_rad_s).z(), 0.075806);
  EXPECT_DOUBLE_EQ((*s.accel_bias_m_s2).y(), 0.103464);
  EXPECT_NEAR((t.states.back().t_ns - s.t_ns) * 1e-9, 83.5, 0.5);
}

TEST(Trajectory, EstimateWithFullPrecisionSeconds) {
  DVIO_REQUIRE_DATA(path, "estimates/vins_mono/V1_01.tum");
  const Trajectory t = ReadTrajectory(path);
  EXPECT_EQ(t.states.front().t_ns, 1403715278958106041LL);
}

std::vector<TrajectoryState> SomeStates() {
  std::vector<TrajectoryState> states;
  for (int i = 0; i < 4; ++i) {
    TrajectoryState s;
    s.t_ns = 1403715274302140000LL + i * 5000001LL;
    s.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0.3 * i, -0.2, 1.0 / 3.0)), Eigen::Vector3d(i, 2.0 / 3.0, -1e-7));
    s.v_w_b = Eigen::Vector3d(0.1, 0.2 * i, 1.0 / 7.0);
    s.gyro_bias_rad_s = Eigen::Vector3d(-0.002153, 0.020744, 0.075806);
    s.accel_bias_m_s2 = Eigen::Vector3d(-0.013337, 0.103464, 0.093086 + i);
    states.push_back(s);
  }
  return states;
}

void ExpectSame(const TrajectoryState& a, const TrajectoryState& b, bool with_extras) {
  EXPECT_EQ(a.t_ns, b.t_ns);
  EXPECT_LT((a.T_w_b.translation() - b.T_w_b.translation()).norm(), 1e-15);
  EXPECT_LT(a.T_w_b.rotation().quaternion().angularDistance(b.T_w_b.rotation().quaternion()), 1e-14);
  if (with_extras) {
    EXPECT_EQ(*a.v_w_b, *b.v_w_b);
    EXPECT_EQ(*a.gyro_bias_rad_s, *b.gyro_bias_rad_s);
    EXPECT_EQ(*a.accel_bias_m_s2, *b.accel_bias_m_s2);
  }
}

TEST(Trajectory, RoundTripsAllFormats) {
  testing::TempDir dir;
  const auto states = SomeStates();
  WriteTumTrajectory(dir.Path("a.txt"), states);
  WriteAslPoseCsv(dir.Path("b.csv"), states);
  WriteAslGroundTruth(dir.Path("c.csv"), states);
  const Trajectory a = ReadTrajectory(dir.Path("a.txt"));
  const Trajectory b = ReadTrajectory(dir.Path("b.csv"));
  const Trajectory c = ReadTrajectory(dir.Path("c.csv"));
  EXPECT_EQ(a.format, TrajectoryFormat::kTum);
  EXPECT_EQ(b.format, TrajectoryFormat::kAslPose);
  EXPECT_EQ(c.format, TrajectoryFormat::kAslGroundTruth);
  for (size_t i = 0; i < states.size(); ++i) {
    ExpectSame(a.states[i], states[i], false);
    ExpectSame(b.states[i], states[i], false);
    ExpectSame(c.states[i], states[i], true);
  }
  std::vector<TrajectoryState> no_velocity = states;
  no_velocity[2].v_w_b.reset();
  EXPECT_THROW(WriteAslGroundTruth(dir.Path("d.csv"), no_velocity), std::invalid_argument);
}

TEST(Trajectory, UndetectableFormatNamesLine) {
  testing::TempDir dir;
  const std::string p = dir.Write("x.txt", "# comment\n1 2 3 4\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(p), "x.txt:2:", "cannot detect");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(dir.Write("e.txt", "#only a header\n")), "e.txt", "no data rows");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(dir.Path("missing.txt")), "missing.txt", "cannot open");
}

const char* kTum = "1.0 0 0 0 0 0 0 1\n";

TEST(Trajectory, MalformedRowsAndTrailingJunk) {
  testing::TempDir dir;
  const std::string p = dir.Write("m.txt", std::string(kTum) + "1.1 0 0 zero 0 0 0 1\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(p), "m.txt:2:", "'zero' is not a number");
  const std::string j = dir.Write("j.txt", std::string(kTum) + "1.1 0 0 0 0 0 0 1\nend\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(j), "j.txt:3:", "expected 8 whitespace");
  TrajectoryReadOptions options;
  options.malformed = RowPolicy::kSkip;
  options.warn = [](const std::string&) {};
  ReadReport report;
  EXPECT_EQ(ReadTrajectory(j, options, &report).states.size(), 2u);
  EXPECT_EQ(report.rows_skipped, 1);
  EXPECT_NE(report.warnings[0].find("j.txt:3:"), std::string::npos);
}

TEST(Trajectory, BadQuaternionAndNonFinite) {
  testing::TempDir dir;
  const std::string q = dir.Write("q.txt", std::string(kTum) + "1.1 0 0 0 0 0 0 0\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(q), "q.txt:2:", "quaternion norm");
  const std::string n = dir.Write("n.csv", "100,0,0,0,1,0,0,0\n200,nan,0,0,1,0,0,0\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(n), "n.csv:2:", "non-finite");
}

TEST(Trajectory, DuplicateDecreasingAndSpreadsheetTimestamps) {
  testing::TempDir dir;
  const std::string d = dir.Write("d.txt", std::string(kTum) + "1.000000000 0 0 0 0 0 0 1\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(d), "d.txt:2:", "duplicate timestamp");
  const std::string r = dir.Write("r.csv", "200,0,0,0,1,0,0,0\n100,0,0,0,1,0,0,0\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(r), "r.csv:2:", "decreasing timestamp");
  const std::string s = dir.Write("s.csv", "1403636579758555392,0,0,0,1,0,0,0\n1.40363657975856E+018,0,0,0,1,0,0,0\n");
  DVIO_EXPECT_THROW_WITH(ReadTrajectory(s), "s.csv:2:", "floating-point notation");
}

}  // namespace
}  // namespace dvio
