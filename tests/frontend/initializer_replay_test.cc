// The monocular initializer on a rendered EuRoC-replay start (issue 13): the synth room
// (synth/scene.h, as `dvio synth` builds it) seen through an undistorted EuRoC-like pinhole
// along the V1_02 ground truth from 40 s (2.7 deg and 4 cm per frame), the start where the
// VO used to initialize at a parallax about 3x the truth, so that its first map and motion
// disagreed in scale and the window re-scaled itself within 1 s (10x DSO's ATE on that
// segment). The cause: frame 2 started at frame 1's pose (no velocity yet), converged to a
// translation that mimics the missing rotation, and every later frame followed it (rotation
// error growing with the true rotation; before the fix here: parallax 2.95x the truth,
// translation direction 34 deg off). Rendered depth and poses are exact, so the test checks
// the parallax |t| x median inverse depth against the true one, the translation scale
// against the depths' scale, and the direction. DVIO_INIT_TRACE=1 prints every frame's
// errors and the energies at the estimate and at the truth.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include "dvio/camera/camera_from_calibration.h"
#include "dvio/camera/reference_cameras.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/io/calibration.h"
#include "dvio/frontend/monocular_initializer.h"
#include "dvio/io/ground_truth.h"
#include "dvio/synth/renderer.h"
#include "dvio/synth/scene.h"
#include "tests/frontend/test_scene.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

const TrajectoryState& Nearest(const Trajectory& t, int64_t t_ns) {
  auto it = std::lower_bound(t.states.begin(), t.states.end(), t_ns,
                             [](const TrajectoryState& s, int64_t x) { return s.t_ns < x; });
  if (it == t.states.end()) return t.states.back();
  if (it != t.states.begin() && std::llabs(std::prev(it)->t_ns - t_ns) < std::llabs(it->t_ns - t_ns)) --it;
  return *it;
}

struct ReplayStart {
  double parallax_ratio = 0.0;   // estimated / true parallax at success
  double scale_ratio = 0.0;      // |t_est| / s over |t_true| (s from the depths' medians)
  double dir_err_deg = 0.0;
  int frames = 0;
  bool success = false;
};

ReplayStart RunReplayStart(const std::string& gt_path, double start_s, const MonocularInitializerOptions& options,
                           synth::SceneKind kind = synth::SceneKind::kRoom) {
  const Trajectory gt = ReadTrajectory(gt_path);
  const SE3 T_b_c = EuRoCCam0ToBody();
  const int64_t t0 = gt.states.front().t_ns + static_cast<int64_t>(start_s * 1e9);
  std::vector<Eigen::Vector3d> path;
  for (const TrajectoryState& s : gt.states) {
    if (s.t_ns >= t0 - 1'000'000'000 && s.t_ns <= t0 + 5'000'000'000) path.push_back((s.T_w_b * T_b_c).translation());
  }
  synth::SceneOptions so;
  so.kind = kind;
  auto scene = std::make_shared<synth::Scene>(synth::MakeScene(so, path));
  const PinholeCamera cam = testing::TestPinhole();
  synth::RenderOptions ro;
  ro.vignetting = 0.0;
  synth::Renderer renderer(cam, scene, ro);
  auto render = [&](int k, cv::Mat* depth) {
    const SE3 T_w_c = Nearest(gt, t0 + k * 50'000'000).T_w_b * T_b_c;
    synth::RenderedFrame f = renderer.Render(T_w_c);
    cv::Mat img;
    f.image.convertTo(img, CV_32F);
    if (depth) *depth = f.depth;
    return ImagePyramid(img, 5);
  };
  cv::Mat depth0;
  MonocularInitializer init(options);
  ReplayStart out;
  if (!init.SetFirstFrame(render(0, &depth0), cam)) return out;
  int k = 0;
  auto truth_at = [&](int j) {
    return (Nearest(gt, t0 + j * 50'000'000).T_w_b * T_b_c).inverse() * (Nearest(gt, t0).T_w_b * T_b_c);
  };
  const std::vector<Eigen::Vector2d> pix = init.candidate_pixels();
  while (init.state() == MonocularInitializer::State::kNeedMore && k < 40) {
    const ImagePyramid pyr = render(++k, nullptr);
    init.AddFrame(pyr);
    if (std::getenv("DVIO_INIT_TRACE")) {
      // Energy at the truth (scaled like the estimate: median inverse depth as estimated).
      std::vector<double> est_id = init.candidate_idepths(), tru_id;
      for (const Eigen::Vector2d& q : pix) {
        const float z = depth0.at<float>(static_cast<int>(q.y() + 0.5), static_cast<int>(q.x() + 0.5));
        tru_id.push_back(z > 0 ? 1.0 / z : 1.0);
      }
      std::vector<double> a = est_id, b = tru_id;
      std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
      std::nth_element(b.begin(), b.begin() + b.size() / 2, b.end());
      const double f = a[a.size() / 2] / b[b.size() / 2];
      for (double& x : tru_id) x *= f;
      const SE3 tr = truth_at(k);
      const SE3 T_true(tr.rotation(), tr.translation() / f);
      Eigen::Matrix<double, 8, 8> H;
      Eigen::Matrix<double, 8, 1> g;
      std::vector<Eigen::Matrix<double, 8, 1>> hxr;
      std::vector<double> hrr, gr;
      const double e_est = init.LinearizeAt(pyr, 0, init.T_cur_first(), init.brightness(), est_id, &H, &g, &hxr, &hrr, &gr);
      const double e_tru = init.LinearizeAt(pyr, 0, T_true, init.brightness(), tru_id, &H, &g, &hxr, &hrr, &gr);
      std::printf("  energy est %.4g truth %.4g\n", e_est, e_tru);
    }
    if (std::getenv("DVIO_INIT_TRACE")) {
      const SE3 tr = truth_at(k);
      const double de = std::acos(std::clamp(init.T_cur_first().translation().normalized().dot(tr.translation().normalized()), -1.0, 1.0)) * 180 / M_PI;
      const double re = (init.T_cur_first().rotation().inverse() * tr.rotation()).Log().norm() * 180 / M_PI;
      std::printf("  frame %d: %s; dir err %.1f deg, rot err %.2f deg, |t| %.4f\n", k, init.message().c_str(), de, re,
                  init.T_cur_first().translation().norm());
    }
  }
  out.frames = k;
  out.success = init.state() == MonocularInitializer::State::kSuccess;
  std::printf("replay start %.1f s: %s\n", start_s, init.message().c_str());
  if (!out.success) return out;
  const SE3 truth = (Nearest(gt, t0 + k * 50'000'000).T_w_b * T_b_c).inverse() * (Nearest(gt, t0).T_w_b * T_b_c);
  std::vector<double> est, tru, ratio;
  for (const ReferencePoint& p : init.points()) {
    const float z = depth0.at<float>(static_cast<int>(p.pixel.y() + 0.5), static_cast<int>(p.pixel.x() + 0.5));
    if (z <= 0.0f) continue;
    est.push_back(p.idepth);
    tru.push_back(1.0 / z);
    ratio.push_back(1.0 / z / p.idepth);
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double s = median(ratio);  // true idepth / estimated idepth
  const double par_est = init.T_cur_first().translation().norm() * median(est);
  const double par_true = truth.translation().norm() * median(tru);
  out.parallax_ratio = par_est / par_true;
  out.scale_ratio = init.T_cur_first().translation().norm() / s / truth.translation().norm();
  out.dir_err_deg = std::acos(std::clamp(init.T_cur_first().translation().normalized().dot(truth.translation().normalized()),
                                         -1.0, 1.0)) * 180.0 / M_PI;
  std::printf("  %zu points, parallax est %.3f true %.3f (ratio %.3f), translation / depth scale %.3f, dir err %.2f deg\n",
              est.size(), par_est, par_true, out.parallax_ratio, out.scale_ratio, out.dir_err_deg);
  return out;
}

TEST(InitializerReplayTest, FastRotatingV1_02StartHasTheTrueParallax) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V1_02_medium.txt");
  const ReplayStart r = RunReplayStart(gt, 40.0, {});
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_NEAR(r.scale_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// The same with DSO's neighbour coupling after the snap (coupling_weight 1, DSO's value).
TEST(InitializerReplayTest, WithNeighbourCouplingTheParallaxIsTrueToo) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V1_02_medium.txt");
  MonocularInitializerOptions o;
  o.coupling_weight = 1.0;
  const ReplayStart r = RunReplayStart(gt, 40.0, o);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_NEAR(r.scale_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// The field scene (synth --scene field: low-contrast walls, 400 tilted boxes) along V2_02
// from 26 s: the snap's and the re-check's 26 restarts used to be compared on the
// whole-frame energy, whose constant out-of-view penalty (8 x outlier_cutoff^2 per point)
// is several times what a mismatched in-view point costs on these dark, low-contrast
// images, so a wrong direction that keeps more points in the image won: 130 deg off,
// parallax 1.86x the truth (compare_common_points false). Compared on the points in view
// in both solutions: 0.8 deg, 1.05x.
TEST(InitializerReplayTest, FieldSceneStartKeepsTheTrueDirection) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V2_02_medium.txt");
  const ReplayStart r = RunReplayStart(gt, 26.0, {}, synth::SceneKind::kField);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_NEAR(r.scale_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// The re-check's replacement must also fit earlier frames (recheck_views): along V2_02 from
// 40 s (field scene) the restarts at the frame that would end the initialization found a
// direction 131 deg from the kept one (0.9 deg off) at 0.54x its energy on the current frame
// (the points in view in both; the dataset's MH_03 s20 hall repair: 0.52x), so a margin on that ratio
// cannot tell them apart. Refitted on the two kept frames nearest 1/3 and 2/3 of the path
// with each solution's depths fixed, the replacement costs 2.2x: kept. With recheck_views 0
// it replaced, and the start diverged (parallax 1.14 after 11 frames).
TEST(InitializerReplayTest, FieldSceneRecheckKeepsADirectionThatFitsEarlierViews) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V2_02_medium.txt");
  const ReplayStart r = RunReplayStart(gt, 40.0, {}, synth::SceneKind::kField);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_NEAR(r.scale_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// The re-check's reason to exist still works with the earlier views: along MH_03 from 20 s
// (hall scene) the snap's direction is 43 deg off; the re-check's replacement (0.36x on the
// current frame, 0.48x on the earlier views) repairs it: 0.2 deg. Without the re-check
// (recheck_directions false) the start ends 42.8 deg off at 1.55x the true parallax.
TEST(InitializerReplayTest, HallStartIsRepairedByTheRecheck) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/MH_03_medium.txt");
  const ReplayStart r = RunReplayStart(gt, 20.0, {}, synth::SceneKind::kHall);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// A fast start along MH_01 from 90 s (hall): the snap comes at frame 1 with the rotation
// left near zero and the motion explained by translation, 65 deg off; the error grows with
// the true rotation (the energy at the truth is 2.7x lower: a search failure) and the 26
// restarts, all from that rotation, do not leave it (58 deg at success, parallax 1.50x). With
// snap_rotation_seed the restarts also start from a rotation-only fit: 0.75 deg, 1.01x.
// Off by default (docs/DESIGN.md).
TEST(InitializerReplayTest, FastHallStartWithTheRotationSeed) {
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/MH_01_easy.txt");
  MonocularInitializerOptions o;
  o.snap_rotation_seed = true;
  const ReplayStart r = RunReplayStart(gt, 90.0, o, synth::SceneKind::kHall);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.parallax_ratio, 1.0, 0.2);
  EXPECT_LT(r.dir_err_deg, 5.0);
}

// Diagnosis of any replay start: DVIO_INIT_GT=<ground truth> DVIO_INIT_START=<s>
// [DVIO_INIT_SCENE=hall] [DVIO_INIT_NO_CV=1] [DVIO_INIT_COUPLING=w] [DVIO_INIT_TRACE=1]
// [DVIO_INIT_VIEWS=n] (recheck_views) [DVIO_INIT_NO_RECHECK=1].
TEST(InitializerReplayTest, DISABLED_AnyStart) {
  const char* gt = std::getenv("DVIO_INIT_GT");
  if (!gt) GTEST_SKIP() << "set DVIO_INIT_GT and DVIO_INIT_START";
  MonocularInitializerOptions o;
  if (std::getenv("DVIO_INIT_COUPLING")) o.coupling_weight = std::atof(std::getenv("DVIO_INIT_COUPLING"));
  if (std::getenv("DVIO_INIT_NO_CV")) o.constant_velocity_from_first = false;
  if (std::getenv("DVIO_INIT_WHOLE_FRAME")) o.compare_common_points = false;
  if (std::getenv("DVIO_INIT_VIEWS")) o.recheck_views = std::atoi(std::getenv("DVIO_INIT_VIEWS"));
  if (std::getenv("DVIO_INIT_NO_RECHECK")) o.recheck_directions = false;
  if (std::getenv("DVIO_INIT_ROT_SEED")) o.snap_rotation_seed = true;
  const char* scene = std::getenv("DVIO_INIT_SCENE");
  RunReplayStart(gt, std::atof(std::getenv("DVIO_INIT_START")), o,
                 scene ? synth::ParseSceneKind(scene) : synth::SceneKind::kRoom);
}

// Diagnosis of an initialization on a rendered (or real) EuRoC-layout sequence, with the
// frames `dvio run` sees (vignette-corrected when cam0/vignette.png exists, undistorted to
// the 640x480 pinhole): DVIO_INIT_DATASET=<mav0> [DVIO_INIT_SKIP=<frames>]
// [DVIO_INIT_NO_RECHECK=1] [DVIO_INIT_NO_CV=1] [DVIO_INIT_VIEWS=n]. Prints per frame the initializer's message,
// its translation direction and rotation errors against the ground truth.
TEST(InitializerReplayTest, DISABLED_DatasetStart) {
  const char* mav0_env = std::getenv("DVIO_INIT_DATASET");
  if (!mav0_env) GTEST_SKIP() << "set DVIO_INIT_DATASET";
  const std::string mav0 = mav0_env;
  const int skip = std::getenv("DVIO_INIT_SKIP") ? std::atoi(std::getenv("DVIO_INIT_SKIP")) : 0;
  MonocularInitializerOptions o;
  if (std::getenv("DVIO_INIT_NO_RECHECK")) o.recheck_directions = false;
  if (std::getenv("DVIO_INIT_NO_CV")) o.constant_velocity_from_first = false;
  if (std::getenv("DVIO_INIT_COUPLING")) o.coupling_weight = std::atof(std::getenv("DVIO_INIT_COUPLING"));
  if (std::getenv("DVIO_INIT_WHOLE_FRAME")) o.compare_common_points = false;
  if (std::getenv("DVIO_INIT_VIEWS")) o.recheck_views = std::atoi(std::getenv("DVIO_INIT_VIEWS"));
  if (std::getenv("DVIO_INIT_ROT_SEED")) o.snap_rotation_seed = true;
  const CameraCalibration calib = LoadEurocCameraYaml(mav0 + "/cam0/sensor.yaml");
  const std::unique_ptr<CameraModel> source = MakeCameraModel(calib);
  const std::string vignette = mav0 + "/cam0/vignette.png";
  const PhotometricCalibration photometric =
      std::filesystem::exists(vignette) ? PhotometricCalibration::Load("", vignette) : PhotometricCalibration();
  const ImagePreprocessor pre(*source, 640, 480, photometric);
  const Trajectory gt = ReadTrajectory(mav0 + "/state_groundtruth_estimate0/data.csv");
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(mav0 + "/cam0/data")) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  auto t_of = [&](size_t i) { return std::stoll(std::filesystem::path(files[i]).stem().string()); };
  auto T_w_c = [&](size_t i) { return Nearest(gt, t_of(i)).T_w_b * calib.T_b_c; };
  auto load = [&](size_t i) { return ImagePyramid(pre.Process(cv::imread(files[i], cv::IMREAD_GRAYSCALE)), 5); };
  MonocularInitializer init(o);
  const size_t first = static_cast<size_t>(skip);
  ASSERT_TRUE(init.SetFirstFrame(load(first), pre.target()));
  for (size_t k = first + 1; k < files.size() && init.state() == MonocularInitializer::State::kNeedMore; ++k) {
    init.AddFrame(load(k));
    const SE3 tr = T_w_c(k).inverse() * T_w_c(first);
    const double cos_dir = init.T_cur_first().translation().normalized().dot(tr.translation().normalized());
    const double de = std::acos(std::clamp(cos_dir, -1.0, 1.0)) * 180 / M_PI;
    const double re = (init.T_cur_first().rotation().inverse() * tr.rotation()).Log().norm() * 180 / M_PI;
    std::vector<double> id = init.candidate_idepths();
    std::nth_element(id.begin(), id.begin() + static_cast<std::ptrdiff_t>(id.size() / 2), id.end());
    std::printf("  frame %zu: %s; dir err %.1f deg, rot err %.2f deg (true rot %.2f deg, |t| %.3f m), rmse %.2f, "
                "|t| est %.4f, median idepth %.3f, in view %.2f\n",
                k - first, init.message().c_str(), de, re, tr.rotation().Log().norm() * 180 / M_PI,
                tr.translation().norm(), init.last_rmse(), init.T_cur_first().translation().norm(),
                id[id.size() / 2], init.last_in_view_fraction());
  }
}

}  // namespace
}  // namespace dvio
