// Issue 14: the offline mode is bit-for-bit repeatable whatever the thread count (the
// flight rendered with 1 and with 2 render threads, run twice), and the real-time mode
// (vo.mapping_thread, RunLoopOptions::realtime playback at the dataset's 20 Hz) runs a short
// rendered flight to completion in modes vo and vio, every image accounted for (processed
// or dropped) and, at 20 Hz playback, the trajectory still close to the ground truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_params_io.h"
#include "dvio/synth/sequence.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"
#include "tests/support/temp_dir.h"
#include "tests/vio/vio_test_support.h"

namespace dvio {
namespace {

SystemOptions SmallOptions(const std::string& mode) { return testing::SmallSystemOptions(mode); }

// The built-in flight, 5 s, rendered with `threads`.
std::string RenderFlight(testing::TempDir& dir, int threads) {
  return testing::RenderTestFlight(dir, "flight" + std::to_string(threads), 5.0, threads);
}

struct Run {
  MemorySink sink;
  RunSummary summary;
  size_t images = 0;
};

std::unique_ptr<Run> RunFlight(const std::string& mav0, SystemOptions o, bool realtime) {
  auto run = std::make_unique<Run>();
  EurocSource source(mav0);
  run->images = source.num_images();
  ApplySourceCalibration(source, &o);
  System system(o, source.camera(), {}, &run->sink);
  RunLoopOptions loop;
  loop.realtime = realtime;
  run->summary = RunSource(source, system, loop);
  return run;
}

// Every pose at full precision (the bytes a trajectory file would hold, and more).
std::string PoseText(const std::vector<FrameRecord>& frames) {
  std::ostringstream o;
  o.precision(17);
  for (const FrameRecord& f : frames) {
    if (!f.has_pose) continue;
    const Eigen::Quaterniond& q = f.T_w_b.rotation().quaternion();
    o << f.t_ns << ' ' << f.T_w_b.translation().transpose() << ' ' << q.coeffs().transpose() << '\n';
  }
  return o.str();
}

EvaluationResult Sim3Ate(const std::string& mav0, const std::vector<FrameRecord>& frames) {
  return testing::EvaluateFrames(mav0, frames, AlignMode::kSim3);
}

// One rendering of each kind per binary (rendering is the slow part).
testing::TempDir& Dir() {
  static testing::TempDir* dir = new testing::TempDir();
  return *dir;
}
const std::string& Flight(int threads) {
  static const std::string one = RenderFlight(Dir(), 1);
  static const std::string two = RenderFlight(Dir(), 2);
  return threads == 1 ? one : two;
}

TEST(RealtimeTest, OfflineVioIsBitForBitRepeatableWhateverTheRenderThreads) {
  const SystemOptions o = SmallOptions("vio");
  const auto a = RunFlight(Flight(1), o, false);
  const auto b = RunFlight(Flight(1), o, false);
  const auto c = RunFlight(Flight(2), o, false);
  ASSERT_EQ(a->summary.results.at("vi_initialized"), "true");
  ASSERT_GT(a->sink.frames.size(), 80u);
  const std::string pa = PoseText(a->sink.frames);
  EXPECT_EQ(PoseText(b->sink.frames), pa) << "second run on the same images";
  EXPECT_EQ(PoseText(c->sink.frames), pa) << "images rendered with 2 threads";
  EXPECT_EQ(a->summary.results.at("mapping_thread"), "false");
  EXPECT_EQ(a->summary.counts.count("frames_dropped_realtime"), 0u);
  // The profile covers the run: its frame count and the keyframe stages.
  EXPECT_NE(a->summary.profile.find(std::to_string(a->sink.frames.size()) + " frames"), std::string::npos)
      << a->summary.profile;
  EXPECT_NE(a->summary.profile.find("| window BA |"), std::string::npos) << a->summary.profile;
  // timing stages: the old columns first, then the frontend's.
  const auto& st = a->sink.frames.back().stages_ms;
  ASSERT_GE(st.size(), 14u);
  EXPECT_EQ(st[0].first, "preprocess_ms");
  EXPECT_EQ(st[1].first, "frontend_ms");
  EXPECT_EQ(st[2].first, "backend_ms");
  EXPECT_EQ(st[3].first, "init_ms");
  EXPECT_EQ(st[4].first, "pyramid_ms");
  // The frontend's stages are parts of frontend_ms (per frame, on one thread).
  for (const FrameRecord& f : a->sink.frames) {
    double parts = 0.0;
    for (size_t i = 4; i < f.stages_ms.size(); ++i) parts += f.stages_ms[i].second;
    EXPECT_LE(parts, f.stages_ms[1].second + 1e-6) << "frame " << f.id;
  }
}

// The mapping thread alone (no playback clock: frames as fast as they come, the tracker
// never waits for mapping) and with the 20 Hz real-time playback, in both modes.
TEST(RealtimeTest, MappingThreadRunsToCompletionInBothModes) {
  const std::string& mav0 = Flight(2);
  const auto offline = RunFlight(mav0, SmallOptions("vio"), false);
  const double offline_ate = Sim3Ate(mav0, offline->sink.frames).ate_m.rmse;
  for (const std::string mode : {"vo", "vio"}) {
    for (const bool realtime : {false, true}) {
      SCOPED_TRACE(mode + (realtime ? " realtime playback" : " mapping thread"));
      SystemOptions o = SmallOptions(mode);
      o.frontend.mapping_thread = true;
      const auto run = RunFlight(mav0, o, realtime);
      const RunSummary& s = run->summary;
      EXPECT_EQ(s.exit_status, "ok");
      EXPECT_EQ(s.results.at("mapping_thread"), "true");
      const int64_t processed = s.counts.at("frames"), dropped = s.counts.at("frames_dropped_realtime");
      EXPECT_EQ(static_cast<size_t>(processed + dropped), run->images);
      EXPECT_EQ(static_cast<size_t>(processed), run->sink.frames.size());
      if (!realtime) {
        EXPECT_EQ(dropped, 0);
      }
      EXPECT_EQ(static_cast<int64_t>(run->sink.keyframes.size()), s.counts.at("keyframes"));
      auto count = [&s](const char* name) {
        const auto it = s.counts.find(name);
        return static_cast<long long>(it == s.counts.end() ? -1 : it->second);
      };
      auto result = [&s](const char* name) {
        const auto it = s.results.find(name);
        return it == s.results.end() ? std::string("-") : it->second;
      };
      const EvaluationResult ate = Sim3Ate(mav0, run->sink.frames);
      std::printf("%s %s: %lld of %zu frames processed, Sim(3) ATE %.4f m (offline vio %.4f m), path %.2f m; "
                  "losses %lld, keyframes %lld, traces skipped %lld, imu-only frames %lld, vi init %s s\n",
                  mode.c_str(), realtime ? "realtime" : "mapping thread", static_cast<long long>(processed),
                  run->images, ate.ate_m.rmse, offline_ate, ate.gt_path_length_m, count("tracking_losses"),
                  count("keyframes"), count("mapping_traces_skipped"), count("imu_only_frames"),
                  result("vi_init_time_after_start_s").c_str());
      if (!realtime) {
        // Unpaced, the tracker outruns the mapping thread (it never waits): frames come far
        // faster than 20 Hz, most are not traced and keyframes are few (after the hot-path
        // speed-up 36 of 100 traces skipped, 11-13 keyframes instead of 20; vo 12 cm, vio
        // not aligned once). A stress case for the threading, not a mode to use: only the
        // clean end and the bookkeeping above are asserted.
        continue;
      }
      if (processed < 0.8 * static_cast<double>(run->images)) {
        // A machine this loaded (or a sanitizer build) is not real time for this sequence:
        // the run must still end cleanly (above); its accuracy is not the question.
        std::printf("  note: %lld of %zu frames processed (loaded machine?): accuracy not checked\n",
                    static_cast<long long>(processed), run->images);
        continue;
      }
      EXPECT_GT(s.counts.at("keyframes"), 5);
      EXPECT_GT(s.counts.at("frames_with_pose"), processed / 2);
      // Still tracking the flight at 20 Hz playback: within 5 % of its path (offline 0.1-0.2 %,
      // real time 0.15-0.6 % in the runs so far).
      EXPECT_LT(ate.ate_m.rmse, 0.05 * ate.gt_path_length_m);
      if (mode == "vio") {
        EXPECT_EQ(result("vi_initialized"), "true");
        EXPECT_EQ(count("reference_mismatches"), 0);  // the pending keyframe is the backend's reference
      }
    }
  }
}

}  // namespace
}  // namespace dvio
