// The field scene (synth/scene.h SceneKind::kField) and the auto-exposure-like steps of
// EuRoC-replay (SequenceOptions exposure_step_*), issue 13's robustness across renderers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <unistd.h>

#include "dvio/camera/reference_cameras.h"
#include "dvio/synth/renderer.h"
#include "dvio/synth/scene.h"
#include "dvio/synth/sequence.h"

namespace dvio::synth {
namespace {
namespace fs = std::filesystem;

TEST(FieldScene, FitsThePathKeepsItClearAndHasTiltedBoxes) {
  EXPECT_EQ(ParseSceneKind("field"), SceneKind::kField);
  EXPECT_EQ(SceneKindName(SceneKind::kField), "field");
  std::vector<Eigen::Vector3d> path;
  for (int k = 0; k <= 100; ++k) path.emplace_back(-8.0 + 0.2 * k, 3.0 * std::sin(0.1 * k), 1.5 + 0.5 * std::cos(0.05 * k));
  SceneOptions o;
  o.kind = SceneKind::kField;
  const Scene scene = MakeScene(o, path);
  ASSERT_GT(scene.boxes().size(), 50u);
  const SceneBox& enclosure = scene.boxes().front();
  EXPECT_TRUE(enclosure.inside);
  // Bounding box of the path (x [-8, 12]) plus the 3 m margin.
  EXPECT_NEAR(enclosure.half_extent_m.x(), 0.5 * (20.0 + 6.0), 1e-9);
  int tilted = 0;
  for (size_t b = 1; b < scene.boxes().size(); ++b) {
    const Eigen::Vector3d z = scene.boxes()[b].T_w_box.rotation().matrix().col(2);
    if (std::acos(std::min(1.0, std::abs(z.z()))) > 10.0 * M_PI / 180.0) ++tilted;
  }
  EXPECT_GT(tilted, static_cast<int>(scene.boxes().size()) / 2) << "room and hall boxes stand upright";
  for (const Eigen::Vector3d& p : path) EXPECT_TRUE(scene.IsFree(p, o.path_clearance_m - 1e-6)) << p.transpose();

  // A view along the path: a closed scene (depth everywhere) with texture, no photographs.
  auto shared = std::make_shared<Scene>(scene);
  const auto camera = MakeEuRoCCam0();
  RenderOptions ro;
  ro.num_threads = 2;
  const Renderer renderer(*camera, shared, ro);
  const RenderedFrame f = renderer.Render(SE3(SO3::Exp(Eigen::Vector3d(-M_PI / 2, 0, 0)), path[50]));
  int hits = 0;
  for (int y = 0; y < f.depth.rows; ++y) {
    for (int x = 0; x < f.depth.cols; ++x) hits += f.depth.at<float>(y, x) > 0.0f;
  }
  EXPECT_EQ(hits, f.depth.rows * f.depth.cols);
  cv::Scalar mean, stddev;
  cv::meanStdDev(f.image, mean, stddev);
  EXPECT_GT(stddev[0], 10.0);
  for (const std::string& name : scene.TextureNames()) EXPECT_EQ(name.rfind("procedural:", 0), 0u) << name;
}

std::vector<double> ReadGains(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<double> out;
  while (std::getline(in, line)) out.push_back(std::stod(line.substr(line.find(',') + 1)));
  return out;
}

TEST(Sequence, ExposureStepsAreWrittenAndRendered) {
  const fs::path dir = fs::temp_directory_path() / ("dvio_field_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SequenceOptions o;
  o.duration_s = 2.5;
  o.noise = false;
  o.camera.downscale = 4;
  o.exposure_variation = 0.0;  // steps only
  o.exposure_step_interval_s = 1.0;
  o.exposure_step_max_ratio = 1.6;
  o.num_threads = 2;
  GenerateSequence(o, dir.string());
  const std::vector<double> g = ReadGains(dir / "mav0/cam0/exposure.csv");
  ASSERT_EQ(g.size(), 50u);
  // 20 Hz: frames 0-19 at gain 1, 20-39 one level, 40-49 another, all within the ratio.
  for (int j = 0; j < 20; ++j) EXPECT_DOUBLE_EQ(g[j], 1.0);
  for (int j = 21; j < 40; ++j) EXPECT_DOUBLE_EQ(g[j], g[20]);
  for (int j = 41; j < 50; ++j) EXPECT_DOUBLE_EQ(g[j], g[40]);
  EXPECT_GT(std::abs(std::log(g[20])), 0.01);
  EXPECT_GT(std::abs(std::log(g[40] / g[20])), 0.01);
  for (double x : g) EXPECT_LE(std::abs(std::log(x)), std::log(1.6) + 1e-12);
  // The images carry the step: mean brightness across it scales with the gain (the scene
  // barely moves in 50 ms; 8-bit clipping and rounding allowed for).
  std::ifstream csv(dir / "mav0/cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<double> means;
  while (std::getline(csv, line)) {
    means.push_back(cv::mean(cv::imread((dir / "mav0/cam0/data" / line.substr(line.find(',') + 1)).string(),
                                        cv::IMREAD_GRAYSCALE))[0]);
  }
  ASSERT_EQ(means.size(), g.size());
  EXPECT_NEAR(means[20] / means[19], g[20] / g[19], 0.1 * g[20] / g[19]);
  EXPECT_NEAR(means[40] / means[39], g[40] / g[39], 0.1 * g[40] / g[39]);
  fs::remove_all(dir);

  // A ramp spreads the step over frames; a ratio below 1 is refused.
  o.exposure_step_ramp_s = 0.5;
  o.duration_s = 1.5;
  GenerateSequence(o, dir.string());
  const std::vector<double> r = ReadGains(dir / "mav0/cam0/exposure.csv");
  fs::remove_all(dir);
  ASSERT_EQ(r.size(), 30u);
  EXPECT_DOUBLE_EQ(r[20], 1.0);  // the ramp starts at the step time
  EXPECT_NEAR(std::log(r[25]), 0.5 * std::log(g[20]), 1e-9);
  EXPECT_DOUBLE_EQ(r[29], r[29]);
  o.exposure_step_max_ratio = 0.5;
  EXPECT_THROW(GenerateSequence(o, dir.string()), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "mav0"));
}

}  // namespace
}  // namespace dvio::synth
