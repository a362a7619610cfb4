// The fault table (issue 17): every fault `dvio corrupt` makes, on the rendered room
// sequence, through `dvio run --mode vo`. Per fault: no crash and the documented exit code
// (README "Run folders and exit codes": 0 ok), the log line naming the cause (and the
// csv file:line where the policy skips an item), completion at least 95% of the clean
// run's where the policy skips items, and Sim(3) ATE within 10% of the clean run's where
// the fault does not touch tracking. Prints the table (fault, exit, completion, ATE).
// Runs through ctest (DVIO_BIN_DIR); skipped otherwise.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/ground_truth.h"
#include "tests/frontend/room_sequence.h"
#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

namespace dvio {
namespace {

using testing::DvioProgram;
using testing::ReadAll;
using testing::RunProgram;

struct Outcome {
  int exit_code = -1;
  std::string log;
  double completion = 0.0;
  double ate_m = -1.0;  // Sim(3) ATE RMSE; -1 when no pose associates
  std::string out_dir;
};

Outcome RunAndEvaluate(const std::string& dvio, const std::string& dataset, const std::string& config,
                       const std::string& out_dir, const Trajectory& gt) {
  Outcome o;
  o.out_dir = out_dir;
  std::string out;
  const int status = RunProgram(dvio + " run --dataset '" + dataset + "' --mode vo --width 376 --height 240 --config '" +
                                    config + "' --no-progress --out '" + out_dir + "'",
                                &out);
  EXPECT_TRUE(WIFEXITED(status)) << "killed by a signal: " << out;  // no crash
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.log = ReadAll(out_dir + "/log.txt");
  try {
    EvaluationOptions options;
    options.align = AlignMode::kSim3;
    const EvaluationResult r = EvaluateTrajectory(gt, ReadTrajectory(out_dir + "/trajectory.txt"), options);
    o.completion = r.completion;
    o.ate_m = r.ate_m.rmse;
  } catch (const std::exception& e) {
    ADD_FAILURE() << out_dir << ": no evaluation: " << e.what();
  }
  return o;
}

// The first log line about a skipped item, a tracking loss, a warning or an error ("" if none).
std::string FirstEventLine(const std::string& log) {
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    for (const char* word : {"skipped", "lost", "warning", "error"}) {
      if (line.find(word) != std::string::npos) return line;
    }
  }
  return "";
}

TEST(FaultTable, EveryFaultOfDvioCorruptThroughDvioRun) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 60;
  const std::string config = testing::WriteRoomSequence(dir, kFrames, /*still=*/false);
  testing::WriteStaticImu(dir, kFrames);
  Trajectory gt;
  gt.format = TrajectoryFormat::kTum;
  for (int k = 0; k < kFrames; ++k) {
    TrajectoryState s;
    s.t_ns = testing::kT0 + k * 50'000'000LL;
    s.T_w_b = testing::Pose(k);
    gt.states.push_back(s);
  }
  const Outcome clean = RunAndEvaluate(dvio, dir.Path("seq/mav0"), config, dir.Path("r_clean"), gt);
  ASSERT_EQ(clean.exit_code, 0) << clean.log;
  ASSERT_GT(clean.ate_m, 0.0);
  ASSERT_GT(clean.completion, 0.8);

  struct Case {
    std::string fault;
    std::string log;        // a line log.txt must hold ("" = none required)
    bool skips_items;       // the per-item skip policy drops something: completion >= 95% of clean
    bool tracking_unaffected;  // ATE within 10% of clean
  };
  // blackout and noise_frames lose tracking and re-initialize: the run's segments.csv splits
  // the trajectory, and the segment before the fault (unaffected) is held to 10% of the
  // clean run over the same span, each aligned on its own (per-segment evaluation).
  const std::vector<Case> cases = {
      // 10% of the frames gone at random, and a x1.6 saturating exposure jump: tracking
      // copes (measured: ATE x1.05 and x1.00 of clean), so both are held to the 10% too.
      {"drop_frames", "", false, true},
      {"blackout", ": lost: ", false, false},
      {"noise_frames", ": lost: ", false, false},
      {"brightness_jump", "", false, true},
      {"missing_images", "skipped (missing_image): ", true, true},
      {"truncated_images", "skipped (unreadable_image): ", true, true},
      {"imu_gap_50ms", "", false, true},
      {"imu_gap_1s", "", false, true},
      {"nan_imu", "skipped (imu_row): ", true, true},
      {"swapped_timestamps", "skipped (image_row): ", true, true},
      {"duplicated_timestamps", "skipped (image_row): ", true, true},
  };
  std::printf("%-22s %4s %10s %10s %8s\n", "fault", "exit", "completion", "ate_m", "ate/clean");
  std::printf("%-22s %4d %10.3f %10.5f %8.3f\n", "clean", clean.exit_code, clean.completion, clean.ate_m, 1.0);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.fault);
    const std::string corrupted = dir.Path("c_" + c.fault);
    std::string out;
    ASSERT_EQ(RunProgram(dvio + " corrupt --dataset '" + dir.Path("seq") + "' --out '" + corrupted + "' --fault " +
                             c.fault + " --at 1.0",
                         &out),
              0)
        << out;
    const Outcome o = RunAndEvaluate(dvio, corrupted + "/mav0", config, dir.Path("r_" + c.fault), gt);
    std::printf("%-22s %4d %10.3f %10.5f %8.3f  %s\n", c.fault.c_str(), o.exit_code, o.completion, o.ate_m,
                o.ate_m / clean.ate_m, FirstEventLine(o.log).c_str());
    EXPECT_EQ(o.exit_code, 0) << o.log;
    if (!c.log.empty()) {
      const size_t at = o.log.find(c.log);
      ASSERT_NE(at, std::string::npos) << o.log;
      if (c.skips_items) {
        // The skip names the file and line it came from.
        const std::string line = o.log.substr(at, o.log.find('\n', at) - at);
        EXPECT_NE(line.find(c.fault == "nan_imu" ? "imu0/data.csv:" : "cam0/data.csv:"), std::string::npos) << line;
      }
    }
    if (c.skips_items) {
      EXPECT_GE(o.completion, 0.95 * clean.completion);
    }
    if (c.tracking_unaffected) {
      EXPECT_LE(o.ate_m, 1.10 * clean.ate_m) << "clean " << clean.ate_m;
    } else {
      EvaluationOptions options;
      options.align = AlignMode::kSim3;
      const SegmentedEvaluation faulty = EvaluatePerSegment(gt, ReadTrajectory(o.out_dir + "/trajectory.txt"),
                                                            ReadSegments(o.out_dir + "/segments.csv"), options);
      ASSERT_FALSE(faulty.segments.empty());
      const SegmentEvaluation& before = faulty.segments.front();
      ASSERT_TRUE(before.evaluated) << before.not_evaluated;
      EXPECT_LT(before.last_t_ns, testing::kT0 + 1'000'000'000LL) << "segment 0 ends at the fault (1.0 s)";
      Trajectory clean_span = ReadTrajectory(clean.out_dir + "/trajectory.txt");
      std::erase_if(clean_span.states, [&](const TrajectoryState& x) { return x.t_ns > before.last_t_ns; });
      const EvaluationResult clean_before = EvaluateTrajectory(gt, clean_span, options);
      std::printf("%-22s segments %zu, before the fault: ATE %.5f m vs clean %.5f m over the same span\n", "",
                  faulty.segments.size(), before.result.ate_m.rmse, clean_before.ate_m.rmse);
      EXPECT_LE(before.result.ate_m.rmse, 1.10 * clean_before.ate_m.rmse);
      // (On this 3 s sequence the run does not re-initialize after the fault: the remaining
      // frames lack the parallax; the 30 s EuRoC-replay fault table has the later segments.)
    }
  }
}

}  // namespace
}  // namespace dvio
