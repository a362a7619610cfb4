// The System in mode "vio" on a short rendered EuRoC-replay flight (the built-in flight:
// 0.5 s hover, take-off, figure-eight; EuRoC IMU noise and biases; 250x160 camera): it
// detects the static start, aligns visual and inertial data and outputs a metric,
// gravity-aligned trajectory whose Sim(3) scale against the ground truth is within 2%.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/factors/imu_params.h"
#include "dvio/io/ground_truth.h"
#include "dvio/synth/sequence.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"
#include "tests/io/temp_files.h"

namespace dvio {
namespace {

SystemOptions SmallVioOptions() {
  SystemOptions o;
  o.mode = "vio";
  o.pinhole_width = 250;
  o.pinhole_height = 160;
  o.init.min_window_s = 2.0;  // a 5 s flight
  o.frontend.pyramid_levels = 4;
  o.frontend.candidates_per_keyframe = 800;
  o.frontend.tracker.num_levels = 4;
  o.frontend.initializer.num_levels = 3;
  o.frontend.initializer.num_points = 800;
  o.frontend.selector.target_points = 800;
  return o;
}

// One rendered flight for the binary (rendering is the slow part).
const std::string& FlightMav0() {
  static testing::TempDir* dir = new testing::TempDir();
  static const std::string mav0 = [] {
    synth::SequenceOptions so;
    so.duration_s = 5.0;
    so.camera.downscale = 3;
    so.num_threads = 2;
    so.seed = 3;
    return synth::GenerateSequence(so, dir->Path("flight")).mav0_path;
  }();
  return mav0;
}

struct VioRun {
  MemorySink sink;
  RunSummary summary;
};

std::unique_ptr<VioRun> RunVio(const SystemOptions& options) {
  auto run = std::make_unique<VioRun>();
  EurocSource source(FlightMav0());
  SystemOptions o = options;
  if (const auto imu = source.imu_calibration()) o.backend.imu = ImuParams::FromNoise(imu->noise);
  System system(o, source.camera(), {}, &run->sink);
  run->summary = RunSource(source, system);
  return run;
}

EvaluationResult Evaluate(const std::vector<FrameRecord>& frames, AlignMode align) {
  const Trajectory gt = ReadTrajectory(FlightMav0() + "/state_groundtruth_estimate0/data.csv");
  Trajectory est;
  for (const FrameRecord& f : frames) {
    if (!f.has_pose) continue;
    TrajectoryState s;
    s.t_ns = f.t_ns;
    s.T_w_b = f.T_w_b;
    est.states.push_back(s);
  }
  EvaluationOptions eo;
  eo.align = align;
  return EvaluateTrajectory(gt, est, eo);
}

TEST(VioSystemTest, RenderedFlightIsMetricWithinTwoPercent) {
  const auto run = RunVio(SmallVioOptions());
  const RunSummary& s = run->summary;
  ASSERT_EQ(s.results.at("vi_initialized"), "true") << s.results.at("vi_init_rejections");
  EXPECT_EQ(s.results.at("trajectory_metric"), "true");
  EXPECT_EQ(s.results.at("static_start").rfind("static start", 0), 0u) << s.results.at("static_start");
  EXPECT_EQ(s.counts.at("tracking_losses"), 0);
  EXPECT_EQ(s.counts.at("reference_mismatches"), 0);
  const EvaluationResult sim3 = Evaluate(run->sink.frames, AlignMode::kSim3);
  const EvaluationResult se3 = Evaluate(run->sink.frames, AlignMode::kSe3);
  std::printf("vio rendered flight: scale error %.2f %%, SE(3) ATE %.4f m, Sim(3) ATE %.4f m, path %.2f m, "
              "%zu poses, vi init at %s s, scale %s\n",
              sim3.scale_error_pct, se3.ate_m.rmse, sim3.ate_m.rmse, se3.gt_path_length_m, se3.num_pairs,
              s.results.at("vi_init_time_after_start_s").c_str(), s.results.at("vi_init_scale").c_str());
  EXPECT_LT(std::abs(sim3.alignment.scale - 1.0), 0.02) << "Sim(3) scale " << sim3.alignment.scale;
  // Metric and gravity-aligned: the SE(3) error is not far above the Sim(3) one.
  EXPECT_LT(se3.ate_m.rmse, 0.02 * se3.gt_path_length_m);
  // The outputs carry the backend's velocity and biases from the alignment on.
  int with_state = 0;
  for (const FrameRecord& f : run->sink.frames) with_state += f.has_imu_state ? 1 : 0;
  EXPECT_GT(with_state, static_cast<int>(run->sink.frames.size()) / 2);
}

}  // namespace
}  // namespace dvio
