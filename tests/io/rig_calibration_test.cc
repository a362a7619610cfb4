// All calibration sources (EuRoC sensor.yaml, Kalibr camchain+imu, DSO camera.txt+pcalib,
// the shipped URDF) give the same EuRoC rig to 1e-12; malformed inputs are located.
#include "dvio/io/rig_calibration.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "dvio/io/text_parsing.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

namespace fs = std::filesystem;

std::string F17(double v) {
  char b[40];
  std::snprintf(b, sizeof(b), "%.17g", v);
  return b;
}

// The raw 4x4 T_BS of a EuRoC sensor.yaml (no projection), as Kalibr would have printed it.
Eigen::Matrix4d RawTbs(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  const std::vector<double> d = YamlDoubles(root["T_BS"], "data", path, 16);
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = d[i];
  return T;
}

std::string KalibrMatrix(const Eigen::Matrix4d& T, const std::string& indent) {
  std::string s;
  for (int r = 0; r < 4; ++r) {
    s += indent + "- [";
    for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + F17(T(r, c));
    s += "]\n";
  }
  return s;
}

std::string KalibrCamera(const std::string& name, const CameraCalibration& cam, const Eigen::Matrix4d& T_BS) {
  std::string s = name + ":\n  T_cam_imu:\n" + KalibrMatrix(T_BS.inverse(), "  ");
  s += "  cam_overlaps: []\n  camera_model: pinhole\n  distortion_coeffs: [";
  for (size_t i = 0; i < cam.distortion.size(); ++i) s += (i ? ", " : "") + F17(cam.distortion[i]);
  s += "]\n  distortion_model: radtan\n  intrinsics: [" + F17(cam.intrinsics[0]) + ", " + F17(cam.intrinsics[1]) + ", " +
       F17(cam.intrinsics[2]) + ", " + F17(cam.intrinsics[3]) + "]\n  resolution: [" + std::to_string(cam.width) + ", " +
       std::to_string(cam.height) + "]\n  rostopic: /" + name + "/image_raw\n  timeshift_cam_imu: 0.0\n";
  return s;
}

class RigSources : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string calib = testing::DataPath("euroc/calibration");
    if (calib.empty()) GTEST_SKIP() << "shared data euroc/calibration not found";
    calib_ = calib;
    for (const char* s : {"cam0", "cam1", "imu0"}) {
      fs::create_directories(dir_.Path(std::string("seq/mav0/") + s));
      fs::copy_file(calib_ + "/" + s + "_sensor.yaml", dir_.Path(std::string("seq/mav0/") + s + "/sensor.yaml"));
    }
    euroc_ = LoadRigFromEuroc(dir_.Path("seq"));
  }
  testing::TempDir dir_;
  std::string calib_;
  RigCalibration euroc_;
};

TEST_F(RigSources, EurocFolderMatchesItsFiles) {
  ASSERT_EQ(euroc_.cameras.size(), 2u);
  EXPECT_EQ(euroc_.cameras[0].name, "cam0");
  EXPECT_EQ(euroc_.cameras[1].name, "cam1");
  ASSERT_TRUE(euroc_.imu.has_value());
  EXPECT_EQ(euroc_.imu->noise.gyro_noise_density, 1.6968e-04);
  EXPECT_EQ(euroc_.Camera("cam0").intrinsics, Eigen::Vector4d(458.654, 457.296, 367.215, 248.375));
  EXPECT_THROW(euroc_.Camera("cam7"), std::out_of_range);
  // The projected rotation is within 1e-11 of the file's 12-digit matrix.
  const Eigen::Matrix4d raw = RawTbs(calib_ + "/cam0_sensor.yaml");
  EXPECT_LT((euroc_.cameras[0].T_b_c.matrix() - raw).cwiseAbs().maxCoeff(), 1e-11);
}

TEST_F(RigSources, KalibrGivesTheSameRigTo1e12) {
  const std::string camchain =
      dir_.Write("camchain-imucam.yaml", KalibrCamera("cam0", euroc_.cameras[0], RawTbs(calib_ + "/cam0_sensor.yaml")) +
                                             KalibrCamera("cam1", euroc_.cameras[1], RawTbs(calib_ + "/cam1_sensor.yaml")));
  const ImuNoise& n = euroc_.imu->noise;
  const std::string flat = dir_.Write("imu.yaml", "rostopic: /imu0\nupdate_rate: 200.0\naccelerometer_noise_density: " +
                                                      F17(n.accel_noise_density) + "\naccelerometer_random_walk: " +
                                                      F17(n.accel_random_walk) + "\ngyroscope_noise_density: " +
                                                      F17(n.gyro_noise_density) + "\ngyroscope_random_walk: " +
                                                      F17(n.gyro_random_walk) + "\n");
  const RigCalibration kalibr = LoadRigFromKalibr(camchain, flat);
  const double diff = RigMaxDifference(euroc_, kalibr);
  EXPECT_LT(diff, 1e-12);
  std::printf("EuRoC vs Kalibr rig: max difference %.3e\n", diff);
  // Kalibr's results file nests the IMU under imu0 with T_i_b.
  const std::string nested = dir_.Write("imu-results.yaml", "imu0:\n  T_i_b:\n" + KalibrMatrix(Eigen::Matrix4d::Identity(), "  ") +
                                                                "  accelerometer_noise_density: 2.0e-3\n  accelerometer_random_walk: 3.0e-3\n"
                                                                "  gyroscope_noise_density: 1.6968e-04\n  gyroscope_random_walk: 1.9393e-05\n"
                                                                "  model: calibrated\n  update_rate: 200.0\n");
  EXPECT_LT(RigMaxDifference(euroc_, LoadRigFromKalibr(camchain, nested)), 1e-12);
}

TEST_F(RigSources, DsoCameraFileGivesTheSameCameraTo1e12) {
  // The shared DSO file: bare 8 numbers (implicit RadTan), absolute pixels.
  RigCalibration dso = LoadRigFromDso(calib_ + "/dso_camera.txt", calib_ + "/pcalib_linear_8bit.txt",
                                      euroc_.cameras[0].T_b_c, euroc_.imu);
  RigCalibration cam0_only = euroc_;
  cam0_only.cameras.resize(1);
  EXPECT_LT(RigMaxDifference(cam0_only, dso), 1e-12);
  ASSERT_EQ(dso.inverse_response.size(), 256u);
  EXPECT_EQ(dso.inverse_response[255], 255.0);
  const DsoCameraFile file = LoadDsoCameraFile(calib_ + "/dso_camera.txt");
  EXPECT_EQ(file.output_mode, "crop");
  EXPECT_EQ(file.output_width, 640);
  // Named model with DSO's relative intrinsics (cx, cy < 1): scaled and shifted by -0.5.
  const CameraCalibration& c = euroc_.cameras[0];
  const std::string relative = dir_.Write(
      "camera.txt", "RadTan " + F17(c.intrinsics[0] / 752) + " " + F17(c.intrinsics[1] / 480) + " " +
                        F17((c.intrinsics[2] + 0.5) / 752) + " " + F17((c.intrinsics[3] + 0.5) / 480) + " " +
                        F17(c.distortion[0]) + " " + F17(c.distortion[1]) + " " + F17(c.distortion[2]) + " " +
                        F17(c.distortion[3]) + "\n752 480\ncrop\n640 480\n");
  EXPECT_LT(RigMaxDifference(cam0_only, LoadRigFromDso(relative, "", c.T_b_c, euroc_.imu)), 1e-12);
}

TEST_F(RigSources, ShippedUrdfGivesTheSameRigTo1e12) {
  // The repository root from this file's path (CMake compiles it by absolute path).
  const std::string urdf = fs::path(__FILE__).parent_path().parent_path().parent_path().string() + "/urdf/euroc_rig.urdf";
  ASSERT_TRUE(fs::exists(urdf)) << urdf;
  const RigCalibration from_urdf = LoadRigFromUrdf(urdf, euroc_);
  const double diff = RigMaxDifference(euroc_, from_urdf);
  EXPECT_LT(diff, 1e-12);
  std::printf("EuRoC vs shipped URDF rig: max difference %.3e\n", diff);
  // And the writer round-trips.
  WriteUrdf(dir_.Path("rig.urdf"), euroc_);
  EXPECT_LT(RigMaxDifference(euroc_, LoadRigFromUrdf(dir_.Path("rig.urdf"), euroc_)), 1e-12);
  // A perturbed rig is detected (the comparison can fail).
  RigCalibration moved = euroc_;
  moved.cameras[1].T_b_c = SE3(moved.cameras[1].T_b_c.rotation(), moved.cameras[1].T_b_c.translation() + Eigen::Vector3d(1e-9, 0, 0));
  EXPECT_GT(RigMaxDifference(euroc_, moved), 5e-10);
}

TEST(RigBadInput, KalibrDsoUrdfErrorsAreLocated) {
  testing::TempDir dir;
  DVIO_EXPECT_THROW_WITH(LoadRigFromKalibr(dir.Write("a.yaml", "foo: 1\n")), "a.yaml", "no 'cam0'");
  DVIO_EXPECT_THROW_WITH(LoadRigFromKalibr(dir.Write("b.yaml", "cam0:\n  camera_model: omni\n")), "b.yaml:2", "omni");
  DVIO_EXPECT_THROW_WITH(
      LoadRigFromKalibr(dir.Write("c.yaml", "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 2, 3]\n")), "c.yaml:3",
      "'intrinsics' has 3 values");
  DVIO_EXPECT_THROW_WITH(LoadRigFromKalibr(dir.Write("d.yaml", "cam0: [1, 2\n")), "d.yaml:", "YAML syntax error");
  DVIO_EXPECT_THROW_WITH(LoadDsoCameraFile(dir.Write("e.txt", "1 2 3\n")), "e.txt", "needs 4 lines");
  DVIO_EXPECT_THROW_WITH(LoadDsoCameraFile(dir.Write("f.txt", "Weird 1 2 3 4\n10 10\ncrop\n10 10\n")), "f.txt:1", "Weird");
  DVIO_EXPECT_THROW_WITH(LoadDsoCameraFile(dir.Write("g.txt", "RadTan 1 2 3 4 5 6 7 x\n10 10\ncrop\n10 10\n")), "g.txt:1",
                         "'x'");
  DVIO_EXPECT_THROW_WITH(LoadDsoCameraFile(dir.Write("h.txt", "1 2 3 4 5 6 7 8\n10\ncrop\n10 10\n")), "h.txt:2", "size");
  DVIO_EXPECT_THROW_WITH(LoadDsoPhotometricResponse(dir.Write("p.txt", "0 1 2 1.5 4\n")), "p.txt:1", "non-decreasing");
  DVIO_EXPECT_THROW_WITH(LoadDsoPhotometricResponse(dir.Write("q.txt", "0 nan\n")), "q.txt:1", "'nan'");
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(dir.Write("u.urdf", "<robot name=\"x\"><link name=\"body\"/>")), "u.urdf",
                         "could not parse");
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(dir.Write("v.urdf", "<robot name=\"x\"><link name=\"base\"/></robot>")), "v.urdf",
                         "no link 'body'");
  const std::string revolute =
      "<robot name=\"x\"><link name=\"body\"/><link name=\"cam0\"/><joint name=\"j\" type=\"revolute\"><parent "
      "link=\"body\"/><child link=\"cam0\"/><axis xyz=\"0 0 1\"/><limit lower=\"0\" upper=\"1\" effort=\"1\" "
      "velocity=\"1\"/></joint></robot>";
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(dir.Write("w.urdf", revolute)), "w.urdf", "not fixed");
  DVIO_EXPECT_THROW_WITH(LoadRigFromEuroc(dir.Path("nothing")), "nothing", "no such folder");
}

// tests/fuzz/urdf_fuzz found TinyXML reading past the text on a UTF-8 sequence cut short at
// its end (corpus/urdf/crash-utf8-cut-short): such text is refused before urdfdom sees it.
TEST(Urdf, InvalidUtf8NulAndPercentAreErrorsNamingTheLine) {
  std::istringstream cut("<?xml version=\"1.0\"?>\n<robot name=\"r\">\n<link name=\"body\"/>\xea\xea");
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(cut, "rig.urdf", "body"), "rig.urdf:3", "invalid UTF-8 at byte 0xEA");
  std::istringstream nul(std::string("<robot name=\"r\">\0</robot>", 24));
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(nul, "rig.urdf", "body"), "rig.urdf:1", "NUL byte");
  // urdfdom logs a malformed value as a printf format: '%' is refused before it sees it
  // (the fuzzer's input had xyz="-0.0216 -0.0640%0.4n...").
  std::istringstream percent("<robot name=\"r\">\n<link name=\"body\"/>\n<origin xyz=\"0 0%0.4n\"/>\n</robot>\n");
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(percent, "rig.urdf", "body"), "rig.urdf:3", "'%'");
  std::istringstream ok("<?xml version=\"1.0\"?>\n<robot name=\"r\xc3\xa9\">\n<link name=\"body\"/>\n</robot>\n");
  EXPECT_EQ(LoadUrdfTransforms(ok, "rig.urdf", "body").size(), 1u);
}

// tests/fuzz/dso_camera_fuzz found an output size of 5.6e27 cast to int (undefined
// behaviour; corpus/dso_camera/crash-output-size-overflows-int): both sizes are integers in
// [1, 1e5], and custom output focal lengths are positive, as the input's.
TEST(RigBadInput, DsoImageSizesAreIntegersInRangeAndOutputFocalLengthsPositive) {
  auto load = [](const std::string& text) {
    std::istringstream in(text);
    return LoadDsoCameraFile(in, "camera.txt");
  };
  const DsoCameraFile ok = load("232 233 234 99 0\n751 4\n200 200 100 100 0\n640 480\n");
  EXPECT_EQ(ok.output_mode, "custom");
  EXPECT_EQ(ok.output_width, 640);
  EXPECT_EQ(ok.output_height, 480);
  DVIO_EXPECT_THROW_WITH(load(" 232 233 234 99 2010\n751 4\ncrop\n5555555555555555555555555556 24\n"), "camera.txt:4",
                         "output size");
  DVIO_EXPECT_THROW_WITH(load("232 233 234 99 0\n751 4\ncrop\n640.5 480\n"), "camera.txt:4", "integers in [1, 1e5]");
  DVIO_EXPECT_THROW_WITH(load("232 233 234 99 0\n751 4\ncrop\n640 0\n"), "camera.txt:4", "output size");
  DVIO_EXPECT_THROW_WITH(load("232 233 234 99 0\n1e6 4\ncrop\n640 480\n"), "camera.txt:2", "input image size");
  DVIO_EXPECT_THROW_WITH(load("232 233 234 99 0\n751 4\n-200 200 100 100 0\n640 480\n"), "camera.txt:3",
                         "output focal lengths must be positive");
}

// A Kalibr imu.yaml with a negative noise density was accepted (the EuRoC reader refuses it);
// the calibration fuzz target's IMU check, added with its parse-once rewrite, flags it
// (corpus/calibration/kalibr-negative-noise-density).
TEST(RigBadInput, KalibrNegativeImuNoiseIsAnErrorNamingTheLine) {
  const std::string camchain =
      "cam0:\n  T_cam_imu: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n  camera_model: pinhole\n"
      "  distortion_coeffs: [0, 0, 0, 0]\n  distortion_model: radtan\n  intrinsics: [458, 457, 367, 248]\n"
      "  resolution: [752, 480]\n";
  const std::string imu_ok =
      "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n"
      "gyroscope_noise_density: 1.7e-04\ngyroscope_random_walk: 1.9e-05\nupdate_rate: 200.0\n";
  std::istringstream cams(camchain), imu(imu_ok);
  const RigCalibration rig = LoadRigFromKalibr(cams, "camchain.yaml", &imu, "imu.yaml");
  ASSERT_TRUE(rig.imu.has_value());
  EXPECT_EQ(rig.imu->noise.accel_random_walk, 3.0e-3);
  for (const std::string key : {"accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density",
                                 "gyroscope_random_walk"}) {
    std::string text = imu_ok;
    text.insert(text.find(key + ": ") + key.size() + 2, "-");
    const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + text.find(key), '\n'));
    std::istringstream cams2(camchain), bad(text);
    DVIO_EXPECT_THROW_WITH(LoadRigFromKalibr(cams2, "camchain.yaml", &bad, "imu.yaml"),
                           "imu.yaml:" + std::to_string(line), key + " must be >= 0");
  }
}

// tests/fuzz/urdf_fuzz found urdfdom leaking the model of a URDF whose joints are not a
// tree (corpus/urdf/leak-joint-is-its-own-parent: a joint with <child link="body"/> under
// <parent link="body"/>): such joint graphs are refused, naming the joint's line.
std::string UrdfWithJoints(const std::string& joints) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n<link name=\"body\"/>\n<link name=\"a\"/>\n"
         "<link name=\"b\"/>\n" + joints + "</robot>\n";  // the joints start on line 6
}
std::string Joint(const std::string& name, const std::string& parent, const std::string& child,
                  const std::string& xyz = "0 0 0") {
  return "<joint name=\"" + name + "\" type=\"fixed\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/><origin xyz=\"" + xyz + "\" rpy=\"0 0 0\"/></joint>\n";
}

TEST(Urdf, JointsThatAreNotATreeAreErrorsNamingTheLine) {
  std::istringstream self(UrdfWithJoints(Joint("j", "body", "a") + Joint("loop", "b", "b")));
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(self, "rig.urdf", "body"), "rig.urdf:7", "'loop' has link 'b' as parent and child");
  std::istringstream two_parents(UrdfWithJoints(Joint("j1", "body", "b") + Joint("j2", "a", "b") + Joint("j3", "body", "a")));
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(two_parents, "rig.urdf", "body"), "rig.urdf:7",
                         "link 'b' is the child of joint 'j2' and of joint 'j1' (line 6)");
  // A cycle apart from the root (urdfdom accepts the file: 'body' is its one root).
  std::istringstream apart(UrdfWithJoints(Joint("ab", "a", "b") + Joint("ba", "b", "a")));
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(apart, "rig.urdf", "body"), "rig.urdf:", "closes a cycle of joints");
  // A cycle below the root: walking down from 'body' would never end.
  std::istringstream below(UrdfWithJoints(Joint("j", "body", "a") + Joint("ab", "a", "b") + Joint("ba", "b", "a")));
  // It enters the cycle at a link that then has two parent joints.
  DVIO_EXPECT_THROW_WITH(LoadUrdfTransforms(below, "rig.urdf", "body"), "rig.urdf:8",
                         "link 'a' is the child of joint 'ba' and of joint 'j' (line 6)");
  // A chain is a tree: body -> a -> b composes the two joints.
  std::istringstream chain(UrdfWithJoints(Joint("j", "body", "a", "1 0 0") + Joint("ab", "a", "b", "0 2 0")));
  const std::map<std::string, SE3> T = LoadUrdfTransforms(chain, "rig.urdf", "body");
  ASSERT_EQ(T.size(), 3u);
  EXPECT_LT((T.at("b").translation() - Eigen::Vector3d(1, 2, 0)).norm(), 1e-15);
  EXPECT_LT((T.at("a").translation() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
}

}  // namespace
}  // namespace dvio
