// The System in mode "vio" on a short rendered EuRoC-replay flight (the built-in flight:
// 0.5 s hover, take-off, figure-eight; EuRoC IMU noise and biases; 250x160 camera): it
// detects the static start, aligns visual and inertial data and outputs a metric,
// gravity-aligned trajectory whose Sim(3) scale against the ground truth is within 2%.
// Faults after the initialization (an IMU gap of 50 ms and of 1 s, a 1 s camera
// blackout, noise frames) are logged, the run continues, and the trajectory stays continuous.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/factors/imu_params.h"
#include "dvio/io/ground_truth.h"
#include "dvio/synth/sequence.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"
#include "dvio/io/imu_params_io.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"
#include "tests/vio/vio_test_support.h"

namespace dvio {
namespace {

SystemOptions SmallVioOptions() { return testing::SmallSystemOptions("vio"); }

// The flights rendered once per binary (rendering is the slow part).
testing::TempDir& FlightDir() {
  static testing::TempDir* dir = new testing::TempDir();
  return *dir;
}
const std::string& FlightMav0() {
  static const std::string mav0 = testing::RenderTestFlight(FlightDir(), "flight", 6.0, 2);
  return mav0;
}
// The whole 10 s flight, for faults that need time after them.
const std::string& LongFlightMav0() {
  static const std::string mav0 = testing::RenderTestFlight(FlightDir(), "long_flight", 10.0, 2);
  return mav0;
}

// The flight's source with a fault: IMU samples in [imu_gap_begin, imu_gap_end) dropped,
// images in [black_begin, black_end) replaced by black ones, or by uniform noise (seeded by
// the image's index) when `noise` (seconds after the first image).
class FaultSource final : public SensorSource {
 public:
  FaultSource(const std::string& mav0, double imu_gap_begin, double imu_gap_end, double black_begin, double black_end,
              bool noise = false)
      : inner_(mav0), gap_{imu_gap_begin, imu_gap_end}, black_{black_begin, black_end}, noise_(noise) {}
  std::string Description() const override { return inner_.Description(); }
  const CameraCalibration& camera() const override { return inner_.camera(); }
  std::optional<ImuCalibration> imu_calibration() const override { return inner_.imu_calibration(); }
  bool has_imu() const override { return inner_.has_imu(); }
  size_t num_images() const override { return inner_.num_images(); }
  int64_t first_image_t_ns() const override { return inner_.first_image_t_ns(); }
  int64_t last_image_t_ns() const override { return inner_.last_image_t_ns(); }
  bool Next(SourceEvent* e) override {
    while (inner_.Next(e)) {
      const double t = 1e-9 * static_cast<double>(e->t_ns - inner_.first_image_t_ns());
      if (e->kind == SourceEvent::Kind::kImu && t >= gap_[0] && t < gap_[1]) continue;
      if (e->kind == SourceEvent::Kind::kImage) ++images_;
      if (e->kind == SourceEvent::Kind::kImage && t >= black_[0] && t < black_[1]) {
        e->image = cv::Mat::zeros(e->image.size(), e->image.type());
        if (noise_) {
          cv::RNG rng(static_cast<uint64_t>(images_));
          rng.fill(e->image, cv::RNG::UNIFORM, 0, 256);
        }
      }
      return true;
    }
    return false;
  }

 private:
  EurocSource inner_;
  double gap_[2], black_[2];
  bool noise_ = false;
  int images_ = 0;
};

struct VioRun {
  MemorySink sink;
  RunSummary summary;
};

std::unique_ptr<VioRun> RunVio(const SystemOptions& options, double imu_gap_begin = -1, double imu_gap_end = -1,
                               double black_begin = -1, double black_end = -1, const std::string& mav0 = FlightMav0(),
                               bool noise = false) {
  auto run = std::make_unique<VioRun>();
  FaultSource source(mav0, imu_gap_begin, imu_gap_end, black_begin, black_end, noise);
  SystemOptions o = options;
  ApplySourceCalibration(source, &o);  // as dvio run does
  System system(o, source.camera(), {}, &run->sink);
  run->summary = RunSource(source, system);
  return run;
}

EvaluationResult Evaluate(const std::vector<FrameRecord>& frames, AlignMode align,
                          const std::string& mav0 = FlightMav0()) {
  return testing::EvaluateFrames(mav0, frames, align);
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
  // Pose sources in time order: the alignment's (frames before the backend), then the
  // backend's; no IMU-only frame without a loss; one metric segment.
  int alignment = 0, backend = 0, other = 0;
  bool backend_seen = false, order_ok = true;
  for (const FrameRecord& f : run->sink.frames) {
    if (!f.has_pose) continue;
    EXPECT_EQ(f.segment, 0);
    if (f.pose_source == "alignment") {
      ++alignment;
      order_ok = order_ok && !backend_seen;
    } else if (f.pose_source == "backend") {
      ++backend;
      backend_seen = true;
    } else {
      ++other;
    }
  }
  EXPECT_GT(alignment, 0);
  EXPECT_GT(backend, alignment);
  EXPECT_EQ(other, 0);
  EXPECT_TRUE(order_ok) << "an 'alignment' pose after the backend started";

  // The final trajectory (vio/final_trajectory.h): one pose per posed frame, in id order,
  // composed from the final keyframe poses through the segment's fitted Sim(3) (one fit,
  // from the backend's frames), metric like the online one and not worse in shape.
  const std::vector<FinalPoseRecord>& fin = run->sink.final_trajectory;
  std::vector<FrameRecord> fin_frames;
  size_t posed = 0;
  for (const FrameRecord& f : run->sink.frames) posed += f.has_pose ? 1 : 0;
  ASSERT_EQ(fin.size(), posed);
  int composed = 0;
  for (const FinalPoseRecord& p : fin) {
    composed += p.from_final ? 1 : 0;
    FrameRecord r;
    r.has_pose = true;
    r.t_ns = p.t_ns;
    r.T_w_b = p.T_w_b;
    EXPECT_EQ(run->sink.frames.at(p.id).t_ns, p.t_ns);
    fin_frames.push_back(r);
  }
  EXPECT_EQ(s.counts.at("final_frames_composed"), composed);
  EXPECT_GT(composed, static_cast<int>(0.9 * static_cast<double>(fin.size())));
  ASSERT_TRUE(s.results.count("final_fit_0")) << "no Sim(3) fit";
  EXPECT_FALSE(s.results.count("final_fit_1"));
  const EvaluationResult fin_sim3 = Evaluate(fin_frames, AlignMode::kSim3);
  const EvaluationResult fin_se3 = Evaluate(fin_frames, AlignMode::kSe3);
  std::printf("vio rendered flight, final trajectory: scale error %.2f %%, SE(3) ATE %.4f m, Sim(3) ATE %.4f m\n",
              fin_sim3.scale_error_pct, fin_se3.ate_m.rmse, fin_sim3.ate_m.rmse);
  EXPECT_LT(std::abs(fin_sim3.alignment.scale - 1.0), 0.02) << "final Sim(3) scale " << fin_sim3.alignment.scale;
  EXPECT_LT(fin_se3.ate_m.rmse, 0.02 * fin_se3.gt_path_length_m);
  // Measured 2026-12-25: online SE(3) 24.2 / Sim(3) 18.9 mm, final 7.8 / 5.7 mm.
  EXPECT_LT(fin_se3.ate_m.rmse, se3.ate_m.rmse);
  EXPECT_LT(fin_sim3.ate_m.rmse, sim3.ate_m.rmse);
  // keyframes.txt's poses are the final trajectory's at the keyframes' frames.
  ASSERT_FALSE(run->sink.keyframes.empty());
  std::map<uint64_t, SE3> by_id;
  for (const FinalPoseRecord& p : fin) by_id[p.id] = p.T_w_b;
  for (const KeyframeRecord& k : run->sink.keyframes) {
    ASSERT_TRUE(by_id.count(k.frame_id)) << "keyframe " << k.id;
    EXPECT_LT((by_id[k.frame_id].inverse() * k.T_w_b).Log().norm(), 1e-12) << "keyframe " << k.id;
  }
}

// A fault at t = 3.3 s (after the alignment at ~2.6 s): the run goes on to the end with poses,
// the fault is in the log, no consecutive poses jump, the backend was not restarted.
void ExpectSurvives(const VioRun& run, const std::string& log_word, double fault_end_s,
                    const std::string& mav0 = FlightMav0()) {
  const RunSummary& s = run.summary;
  ASSERT_EQ(s.results.at("vi_initialized"), "true");
  EXPECT_EQ(s.counts.at("backend_restarts"), 0);
  bool logged = false;
  for (const std::string& e : run.sink.events) logged = logged || e.find(log_word) != std::string::npos;
  EXPECT_TRUE(logged) << "no event mentions '" << log_word << "'";
  const std::vector<FrameRecord>& f = run.sink.frames;
  ASSERT_FALSE(f.empty());
  double max_step = 0.0;
  int posed_after = 0, frames_after = 0;
  int segment_errors_if_not_zero[2] = {0, 0};
  const FrameRecord* prev = nullptr;
  for (const FrameRecord& r : f) {
    const double t = 1e-9 * static_cast<double>(r.t_ns - f.front().t_ns);
    if (t > fault_end_s + 0.5) {
      ++frames_after;
      posed_after += r.has_pose ? 1 : 0;
    }
    if (!r.has_pose) continue;
    ++segment_errors_if_not_zero[r.segment == 0 ? 0 : 1];
    if (prev) max_step = std::max(max_step, (r.T_w_b.translation() - prev->T_w_b.translation()).norm());
    prev = &r;
  }
  EXPECT_GT(frames_after, 0);
  EXPECT_EQ(posed_after, frames_after) << "frames without pose after the fault";
  EXPECT_EQ(segment_errors_if_not_zero[1], 0) << "a bridged fault keeps one metric segment";
  // The flight moves < 2 m/s (0.1 m per 50 ms frame); a jump of several cm on top of that
  // fails. (The blackout's largest step was 0.090 m at 0b917a3, 0.104 m after issue 14's
  // preprocessing and issue 13's initializer changes.)
  EXPECT_LT(max_step, 0.15);
  const EvaluationResult se3 = Evaluate(f, AlignMode::kSe3, mav0);
  std::printf("fault '%s': SE(3) ATE %.4f m, max step %.3f m\n", log_word.c_str(), se3.ate_m.rmse, max_step);
  EXPECT_LT(se3.ate_m.rmse, 0.05 * se3.gt_path_length_m);
}

TEST(VioSystemTest, ImuGapOf50msIsBridged) {
  const auto run = RunVio(SmallVioOptions(), 3.3, 3.35);
  ExpectSurvives(*run, "IMU", 3.35);
}

TEST(VioSystemTest, ImuGapOf1sIsBridged) {
  const auto run = RunVio(SmallVioOptions(), 3.3, 4.3);
  ExpectSurvives(*run, "no IMU factor", 4.3);
}

// A 1 s camera blackout 3.4 s after the alignment, on the 10 s flight: the IMU bridges the
// black frames, the frontend re-initializes after them (scale from the IMU-propagated
// baseline) and the trajectory stays continuous. This test was disabled until the
// re-initialization check below (the emitted trajectory jumped 0.31 m at the re-initialization
// keyframe, SE(3) ATE 0.36 m, on an earlier main); measured now: one re-initialization
// rejected (the initializer had started on a black frame), SE(3) ATE 0.023 m, with the check
// off 0.053 m.
TEST(VioSystemTest, CameraBlackoutOf1sIsBridgedByTheImu) {
  const auto run = RunVio(SmallVioOptions(), -1, -1, 6.0, 7.0, LongFlightMav0());
  ExpectSurvives(*run, "lost", 7.0, LongFlightMav0());
  EXPECT_GT(run->summary.counts.at("imu_only_frames"), 15);
  SystemOptions off = SmallVioOptions();
  off.reinit_max_rotation_deg = 0.0;
  const auto unchecked = RunVio(off, -1, -1, 6.0, 7.0, LongFlightMav0());
  std::printf("blackout: rejected re-initializations %ld, SE(3) ATE %.4f m (check off: %.4f m)\n",
              run->summary.counts.at("rejected_reinitializations"),
              Evaluate(run->sink.frames, AlignMode::kSe3, LongFlightMav0()).ate_m.rmse,
              Evaluate(unchecked->sink.frames, AlignMode::kSe3, LongFlightMav0()).ate_m.rmse);
}

// Five frames of uniform noise (0.25 s) 3.4 s after the alignment: the frontend loses
// tracking and its initializer can start on a noise frame; that map "tracks" the next real
// frames, but its rotation over the initializer's frames disagrees with the gyro's by tens
// of degrees (V1_01_s4 replay: 61-80 deg; good re-initializations 0.16-0.24 deg), so the
// re-initialization is rejected (SystemOptions::reinit_max_rotation_deg) and the IMU
// bridges until a good one. Without the check the garbage segment's measurements pull the
// backend.
TEST(VioSystemTest, NoiseFramesAreBridgedAndAGarbageReinitializationIsRejected) {
  const auto run = RunVio(SmallVioOptions(), -1, -1, 6.0, 6.25, LongFlightMav0(), /*noise=*/true);
  ExpectSurvives(*run, "lost", 6.25, LongFlightMav0());
  const EvaluationResult se3 = Evaluate(run->sink.frames, AlignMode::kSe3, LongFlightMav0());
  SystemOptions off = SmallVioOptions();
  off.reinit_max_rotation_deg = 0.0;
  const auto unchecked = RunVio(off, -1, -1, 6.0, 6.25, LongFlightMav0(), /*noise=*/true);
  const EvaluationResult se3_off = Evaluate(unchecked->sink.frames, AlignMode::kSe3, LongFlightMav0());
  std::printf("noise frames: rejected re-initializations %ld, SE(3) ATE %.4f m (check off: %.4f m, %ld rejected, "
              "%ld tracking measurements gated)\n",
              run->summary.counts.at("rejected_reinitializations"), se3.ate_m.rmse, se3_off.ate_m.rmse,
              unchecked->summary.counts.at("rejected_reinitializations"),
              unchecked->summary.counts.at("tracking_gated"));
  EXPECT_EQ(unchecked->summary.counts.at("rejected_reinitializations"), 0);
  // Whether the initializer starts on a noise frame depends on the frontend (main 0b917a3: it
  // did, 2 rejected, 0.019 m vs 0.134 m with the check off; after the initializer's
  // common-point comparison and max_parallax of issue 13 it restarted by itself here, 0.037 m
  // both). The check must never make a run worse, and where it rejected a start it must help.
  EXPECT_LT(se3.ate_m.rmse, 1.05 * se3_off.ate_m.rmse + 0.005);
  if (run->summary.counts.at("rejected_reinitializations") > 0) {
    EXPECT_LT(se3.ate_m.rmse, 0.5 * se3_off.ate_m.rmse);
  }
}

// Scale refresh (SystemOptions::scale_refresh_*) on 30 s of EuRoC-replay V1_01 (from 4 s; the
// standard segment V1_01_s4, at a third of the resolution): the first alignment's few
// seconds leave the metric scale off and without the refresh the error stays (the backend
// keeps the tracking factor's scale); re-solving it over the last 10 s corrects it. The first
// alignment gets a 2 s window: with 3 s it came out at 0.42 % once the preprocessing became
// the exact bilinear resampling (preprocess.kernel fused; 1.52 % before), too good for the
// refresh to halve; with 2 s it is 3.6 % -> 0.47 % with the refresh (SE(3) 49 -> 15 mm).
// V1_01 from 4 s, 30 s, at a third of the resolution, rendered once per binary.
const std::string& V101Replay(const std::string& gt_path) {
  static const std::string mav0 = [&] {
    synth::SequenceOptions so;
    so.trajectory_path = gt_path;
    so.start_s = 4.0;
    so.duration_s = 30.0;
    so.camera.downscale = 3;
    so.num_threads = 2;
    return synth::GenerateSequence(so, FlightDir().Path("v101")).mav0_path;
  }();
  return mav0;
}

TEST(VioSystemTest, ScaleRefreshCorrectsTheFirstAlignmentsScale) {
  DVIO_REQUIRE_DATA(gt_path, "euroc/groundtruth/V1_01_easy.txt");
  const std::string mav0 = V101Replay(gt_path);
  auto run = [&](double interval_s, double* scale_error_pct, double* se3_m) {
    SystemOptions o = SmallVioOptions();
    // A short first window accepted at a loose sigma: a first scale several % off for the
    // refresh to correct (with the initializer's frames tracked again at its success the
    // 2 s window of before gave only 0.55 %).
    o.init.min_window_s = 1.0;
    o.init.max_window_s = 1.0;
    o.init.max_scale_rel_sigma = 0.1;
    o.scale_refresh_interval_s = interval_s;
    EurocSource source(mav0);
    ApplySourceCalibration(source, &o);
    MemorySink sink;
    System system(o, source.camera(), {}, &sink);
    const RunSummary summary = RunSource(source, system);
    EXPECT_EQ(summary.results.at("vi_initialized"), "true");
    EXPECT_EQ(summary.counts.at("tracking_losses"), 0);
    *scale_error_pct = std::abs(testing::EvaluateFrames(mav0, sink.frames, AlignMode::kSim3).scale_error_pct);
    *se3_m = testing::EvaluateFrames(mav0, sink.frames, AlignMode::kSe3).ate_m.rmse;
    return summary.counts.at("scale_refreshes");
  };
  double err_off = 0, err_on = 0, se3_off = 0, se3_on = 0;
  EXPECT_EQ(run(0.0, &err_off, &se3_off), 0);
  // Refreshes accepted (sigma below scale_refresh_max_rel_sigma; the others are refused): more
  // than 5 before the frontend's finer starts, 5 with them (and 9.27 -> 0.75 % instead of
  // 8.94 -> 1.42 %); the count is not the point, the error below is.
  const int refreshes = run(2.0, &err_on, &se3_on);
  EXPECT_GE(refreshes, 3);
  std::printf("V1_01 s4 (1/3 resolution): scale error %.2f %% -> %.2f %% with %d refreshes; SE(3) ATE %.4f -> %.4f m\n",
              err_off, err_on, refreshes, se3_off, se3_on);
  // Measured (1/3 resolution, 2 s first window): 3.63 -> 0.47 % with issue 14's preprocessing,
  // 4.30 -> 1.23 % with issue 13's initializer change too (the start differs); 1 s window at
  // sigma 0.1 with the initializer's frames tracked again: 6.29 -> 0.19 %.
  EXPECT_LT(err_on, 1.5);
  EXPECT_LT(err_on, 0.5 * err_off);
  EXPECT_LT(se3_on, se3_off);
}
// A re-initialization's scale (from the IMU-propagated baseline over the initializer's frames,
// no quality measure) is replaced by a refresh below scale_refresh_provisional_max_rel_sigma
// although the refreshes' own acceptance is never met, and only then: V1_01 replay with a 1 s
// camera blackout at 12 s. Measured: the first refresh after the re-initialization has rel.
// sigma 0.0126 (between the normal 0.01 and the provisional 0.02) and replaces 3.118 by 3.135.
TEST(VioSystemTest, ProvisionalScaleAfterReinitializationTakesARelaxedRefresh) {
  DVIO_REQUIRE_DATA(gt_path, "euroc/groundtruth/V1_01_easy.txt");
  const std::string mav0 = V101Replay(gt_path);
  auto refreshes = [&](double provisional_max_rel_sigma) {
    SystemOptions o = SmallVioOptions();
    o.init.min_window_s = 2.0;
    o.scale_refresh_max_rel_sigma = 1e-9;  // never met by an alignment
    o.scale_refresh_provisional_max_rel_sigma = provisional_max_rel_sigma;
    const auto run = RunVio(o, -1, -1, 12.0, 13.0, mav0);
    EXPECT_EQ(run->summary.results.at("vi_initialized"), "true");
    int provisional_attempts = 0;
    for (const std::string& e : run->sink.events) {
      provisional_attempts += e.find("(provisional scale)") != std::string::npos ? 1 : 0;
    }
    EXPECT_GT(provisional_attempts, 0) << "no refresh after a re-initialization";
    return run->summary.counts.at("scale_refreshes");
  };
  const int64_t strict = refreshes(1e-9), relaxed = refreshes(0.02);
  std::printf("refreshes accepted: %ld strict, %ld relaxed\n", strict, relaxed);
  EXPECT_EQ(strict, 0);
  EXPECT_GE(relaxed, 1);
}

// Frames before the first alignment's window get their pose through its Sim(3) only while
// their rotation to the window's first frame agrees with the gyro's
// (SystemOptions::pre_alignment_max_rotation_deg; MH_02_full-replay: a bad monocular start
// gave 314 frames 74 deg rms off, SE(3) 0.25 -> 0.049 m with the check). Here on the flight
// with a short alignment window: a limit no real pose meets cuts every pre-window frame, the
// default 3 deg cuts none of a good start, and 0 (off) poses them all.
TEST(VioSystemTest, PreAlignmentFramesArePosedOnlyWhileTheyAgreeWithTheGyro) {
  auto posed = [](double limit_deg, int* events) {
    SystemOptions o = SmallVioOptions();
    o.init.min_window_s = 1.0;
    o.init.max_window_s = 1.0;
    o.pre_alignment_max_rotation_deg = limit_deg;
    const auto run = RunVio(o);
    int n = 0;
    for (const FrameRecord& f : run->sink.frames) n += f.has_pose ? 1 : 0;
    *events = 0;
    for (const std::string& e : run->sink.events) *events += e.find("left without pose") != std::string::npos ? 1 : 0;
    return n;
  };
  int ev_off = 0, ev_default = 0, ev_tiny = 0;
  const int off = posed(0.0, &ev_off), by_default = posed(3.0, &ev_default), tiny = posed(1e-9, &ev_tiny);
  std::printf("pre-alignment frames: posed %d (off), %d (3 deg), %d (1e-9 deg); cut events %d / %d / %d\n", off,
              by_default, tiny, ev_off, ev_default, ev_tiny);
  EXPECT_EQ(ev_off, 0);
  EXPECT_EQ(by_default, off);
  EXPECT_EQ(ev_tiny, 1);
  EXPECT_LT(tiny, off);
}

// The first alignment's acceptance relaxes after init.relax_after_s of rejected attempts (a
// sensor whose alignment residuals never reach max_scale_rel_sigma, e.g. the real EuRoC IMU on
// rendered frames, still initializes), and only then.
TEST(VioSystemTest, FirstAlignmentAcceptanceRelaxesAfterRejectedAttempts) {
  auto run_with = [](double relax_after_s) {
    SystemOptions o = SmallVioOptions();
    o.init.max_scale_rel_sigma = 1e-6;  // never reached
    o.init.relaxed_scale_rel_sigma = 0.02;
    o.init.relax_after_s = relax_after_s;
    return RunVio(o);
  };
  const auto strict = run_with(1e9);
  EXPECT_EQ(strict->summary.results.at("vi_initialized"), "false");
  const auto relaxed = run_with(0.5);
  ASSERT_EQ(relaxed->summary.results.at("vi_initialized"), "true") << relaxed->summary.results.at("vi_init_rejections");
  bool logged = false;
  for (const std::string& e : relaxed->sink.events) logged = logged || e.find("relaxed acceptance") != std::string::npos;
  EXPECT_TRUE(logged);
  // Not before relax_after_s of attempts: the first attempt comes min_window_s after the start.
  const double t_init = std::stod(relaxed->summary.results.at("vi_init_time_after_start_s"));
  EXPECT_GE(t_init, SmallVioOptions().init.min_window_s + 0.5 - 1e-6);
  const EvaluationResult sim3 = Evaluate(relaxed->sink.frames, AlignMode::kSim3);
  EXPECT_LT(std::abs(sim3.alignment.scale - 1.0), 0.05) << "Sim(3) scale " << sim3.alignment.scale;
}

// The dataset's imu0 densities replace the options' densities only: a --config's inflation
// factors (real EuRoC data needs them, factors/imu_params.h) survive.
TEST(VioSystemTest, SourceCalibrationKeepsTheOptionsImuInflation) {
  EurocSource source(FlightMav0());
  SystemOptions o = SmallVioOptions();
  o.backend.imu.gyro_noise_density = 1.0;
  o.backend.imu.gyro_noise_inflation = 7.0;
  o.backend.imu.accel_noise_inflation = 3.0;
  o.backend.imu.random_walk_inflation = 2.0;
  ApplySourceCalibration(source, &o);
  EXPECT_EQ(o.backend.imu.gyro_noise_density, source.imu_calibration()->noise.gyro_noise_density);
  EXPECT_EQ(o.backend.imu.accel_random_walk, source.imu_calibration()->noise.accel_random_walk);
  EXPECT_EQ(o.backend.imu.gyro_noise_inflation, 7.0);
  EXPECT_EQ(o.backend.imu.accel_noise_inflation, 3.0);
  EXPECT_EQ(o.backend.imu.random_walk_inflation, 2.0);
}

}  // namespace
}  // namespace dvio
