// The std::istream overloads of the text readers (what the fuzz targets in tests/fuzz use):
// the same result as the path reader on the same bytes, and messages that name the given
// display name and line.
#include <gtest/gtest.h>

#include <sstream>

#include "dvio/io/euroc_dataset.h"
#include "dvio/io/g2o.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "dvio/io/rig_calibration.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

// Runs f and returns the ParseError/runtime_error message ("" if nothing was thrown).
template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(InMemoryReaders, ImuStreamMatchesFileAndNamesTheLine) {
  const std::string text = "#t,wx,wy,wz,ax,ay,az\n100,0.1,0.2,0.3,1,2,9.8\n200,0.1,0.2,0.3,1,2,9.7\n";
  testing::TempDir dir;
  const auto from_file = ReadImuCsv(dir.Write("imu.csv", text));
  std::istringstream in(text);
  const auto from_memory = ReadImuCsv(in, "mem.csv");
  ASSERT_EQ(from_memory.size(), 2u);
  ASSERT_EQ(from_file.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(from_memory[i].t_ns, from_file[i].t_ns);
    EXPECT_EQ(from_memory[i].accel_m_s2, from_file[i].accel_m_s2);
  }
  std::istringstream bad("100,0,0,0,0,0,1\n50,0,0,0,0,0,1\n");
  EXPECT_EQ(ErrorOf([&] { ReadImuCsv(bad, "mem.csv"); }).rfind("mem.csv:2: decreasing timestamp", 0), 0u);
  std::istringstream empty("# only a header\n");
  EXPECT_EQ(ErrorOf([&] { ReadImuCsv(empty, "mem.csv"); }), "mem.csv: no IMU samples (empty file or only comments)");
}

TEST(InMemoryReaders, TrajectoryStreamDetectsTheFormat) {
  const std::string tum = "# t tx ty tz qx qy qz qw\n1.5 1 2 3 0 0 0 1\n2.5 1 2 4 0 0 0 1\n";
  std::istringstream in(tum);
  const Trajectory t = ReadTrajectory(in, "mem.txt");
  EXPECT_EQ(t.format, TrajectoryFormat::kTum);
  ASSERT_EQ(t.states.size(), 2u);
  EXPECT_EQ(t.states[1].t_ns, 2500000000);
  EXPECT_EQ(t.states[1].T_w_b.translation().z(), 4.0);
  std::istringstream asl("1,0,0,0,1,0,0,0\n2,0,0,0,2,0,0,0\n");
  EXPECT_EQ(ErrorOf([&] { ReadTrajectory(asl, "gt.csv"); }).rfind("gt.csv:2: quaternion norm 2", 0), 0u);
}

TEST(InMemoryReaders, ImageListStreamChecksOrderAndOptionallyFiles) {
  const std::string text = "#timestamp [ns],filename\n10,a.png\n20,b.png\n20,c.png\n";
  EurocOptions options;
  options.non_monotonic = RowPolicy::kSkip;
  options.warn = [](const std::string&) {};
  std::istringstream in(text);
  ReadReport report;
  const auto list = ReadImageList(in, "cam0/data.csv", "/seq/cam0/data", options, &report, false);
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[1].path, "/seq/cam0/data/b.png");
  EXPECT_EQ(list[1].csv_line, 3);
  EXPECT_EQ(report.rows_skipped, 1);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_EQ(report.warnings[0].rfind("cam0/data.csv:4: skipped row: duplicate image timestamp 20", 0), 0u);
  std::istringstream again(text);
  EXPECT_EQ(ErrorOf([&] { ReadImageList(again, "cam0/data.csv", "/nonexistent", EurocOptions{}); })
                .rfind("cam0/data.csv:2: listed image /nonexistent/a.png does not exist", 0),
            0u);
}

// Found by tests/fuzz/image_list_fuzz: "7,/////////" made the entry's path "/////////"
// (std::filesystem: dir / "/x" is "/x"), an image outside the camera folder, without a word.
TEST(InMemoryReaders, AbsoluteImageFilenameIsAMalformedRow) {
  std::istringstream in("10,a.png\n20,/etc/passwd\n");
  EXPECT_EQ(ErrorOf([&] { ReadImageList(in, "cam0/data.csv", "/seq/cam0/data", EurocOptions{}, nullptr, false); }),
            "cam0/data.csv:2: filename '/etc/passwd' is an absolute path (expected a file in /seq/cam0/data)");
  EurocOptions skip;
  skip.image_rows = RowPolicy::kSkip;
  skip.warn = [](const std::string&) {};
  std::istringstream again("10,a.png\n20,/etc/passwd\n30,c.png\n");
  const auto list = ReadImageList(again, "cam0/data.csv", "/seq/cam0/data", skip, nullptr, false);
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[1].path, "/seq/cam0/data/c.png");
}

TEST(InMemoryReaders, G2oStreamNamesTheLine) {
  std::istringstream in("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n");
  const G2oGraph g = ReadG2o(in, "mem.g2o");
  EXPECT_EQ(g.dim, 2);
  EXPECT_EQ(g.num_edges(), 1u);
  std::istringstream bad("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n");
  EXPECT_EQ(ErrorOf([&] { ReadG2o(bad, "mem.g2o"); }),
            "mem.g2o:2: edge names vertex 7, which no VERTEX line declares");
}

TEST(InMemoryReaders, CalibrationStreamsMatchFiles) {
  const std::string cam =
      "T_BS: {rows: 4, cols: 4, data: [1, 0, 0, 0.1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}\n"
      "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\nintrinsics: [458, 457, 367, 248]\n"
      "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 0.00002]\n";
  std::istringstream in(cam);
  const CameraCalibration c = LoadEurocCameraYaml(in, "sensor.yaml", "cam3");
  EXPECT_EQ(c.name, "cam3");
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.intrinsics[0], 458.0);
  EXPECT_EQ(c.T_b_c.translation().x(), 0.1);
  std::istringstream bad("rate_hz: 20\n");
  EXPECT_NE(ErrorOf([&] { LoadEurocCameraYaml(bad, "sensor.yaml", "cam0"); }).find("sensor.yaml"), std::string::npos);
  std::istringstream dso("Pinhole 0.5 0.6 0.5 0.5 0\n640 480\ncrop\n640 480\n");
  const DsoCameraFile f = LoadDsoCameraFile(dso, "camera.txt");
  EXPECT_EQ(f.camera.intrinsics[0], 320.0);
  std::istringstream short_file("Pinhole 0.5 0.6 0.5 0.5 0\n");
  EXPECT_EQ(ErrorOf([&] { LoadDsoCameraFile(short_file, "camera.txt"); }).rfind("camera.txt:1: DSO camera.txt needs 4", 0),
            0u);
}

}  // namespace
}  // namespace dvio
