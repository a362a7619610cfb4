// dvio bench machinery with a fake runner (the pipeline is not needed to test the table),
// ground-truth lookup, and `dvio eval` as a program (its last line and its errors).
#include "dvio/benchmarks/harness/bench.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/text_parsing.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<TrajectoryState> Circle(int n, double offset_z) {
  std::vector<TrajectoryState> states;
  for (int i = 0; i < n; ++i) {
    TrajectoryState s;
    s.t_ns = 1'000'000'000LL + i * 50'000'000LL;
    const double a = 0.05 * i;
    s.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0, 0, a)), Eigen::Vector3d(std::cos(a), std::sin(a), offset_z * (i % 2)));
    states.push_back(s);
  }
  return states;
}

// Writes the run-outputs contract with a trajectory that is the gt with a +-z zigzag.
class FakeRunner : public SequenceRunner {
 public:
  std::string Name() const override { return "fake"; }
  SequenceRunReport Run(const SequenceRunRequest& request) override {
    SequenceRunReport report;
    if (SequenceName(request.dataset) == "broken") {
      report.exit_status = "failed";
      report.message = "pipeline crashed";
      return report;
    }
    RunOutputs outputs(request.out_dir, RunInfo{"fake", "0", "x", request.dataset, {}});
    for (const auto& s : Circle(100, 0.02)) {
      outputs.WriteFrame(s.t_ns, s.T_w_b);
      outputs.WriteTiming(s.t_ns, 5.0);
    }
    outputs.Finish("ok");
    report.trajectory_path = outputs.Path("trajectory.txt");
    report.wall_s = 1.0;
    return report;
  }
};

// Writes a trajectory the way a run killed mid-way leaves it: the process (a child) started
// the run folder and died without finishing (no destructor ran: SIGKILL).
class KilledRunner : public SequenceRunner {
 public:
  std::string Name() const override { return "killed"; }
  SequenceRunReport Run(const SequenceRunRequest& request) override {
    const pid_t child = fork();
    if (child == 0) {
      RunOutputs outputs(request.out_dir, RunInfo{"fake", "0", "x", request.dataset, {}});
      for (const auto& s : Circle(100, 0.02)) outputs.WriteFrame(s.t_ns, s.T_w_b);
      std::_Exit(0);
    }
    int status = 0;
    waitpid(child, &status, 0);
    SequenceRunReport report;  // the runner itself saw nothing wrong
    report.trajectory_path = request.out_dir + "/trajectory.txt";
    report.wall_s = 1.0;
    return report;
  }
};

// A monocular run: the true camera poses at half scale in a rotated world, written as body
// poses T_w_c T_c_b with the metric lever arm (what `dvio run --mode vo` writes).
SE3 CameraInBody() {
  return SE3(SO3::Exp(Eigen::Vector3d(0.02, -0.01, 1.57)), Eigen::Vector3d(-0.0216, -0.0647, 0.0098));
}
std::vector<TrajectoryState> Wobble(int n) {
  std::vector<TrajectoryState> states;
  for (int i = 0; i < n; ++i) {
    const double t = 0.05 * i;
    TrajectoryState st;
    st.t_ns = 1'000'000'000LL + i * 50'000'000LL;
    st.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0.3 * std::sin(t), 0.4 * std::cos(0.7 * t), 0.5 * t)),
                   Eigen::Vector3d(2 * std::sin(0.5 * t), std::cos(0.3 * t), 0.2 * t));
    states.push_back(st);
  }
  return states;
}
class MonocularRunner : public SequenceRunner {
 public:
  std::string Name() const override { return "monocular"; }
  SequenceRunReport Run(const SequenceRunRequest& request) override {
    RunOutputs outputs(request.out_dir, RunInfo{"fake", "0", "x", request.dataset, {}});
    const SE3 T_b_c = CameraInBody();
    const SO3 R_vo_w = SO3::Exp(Eigen::Vector3d(0.3, -0.2, 1.0));
    for (const auto& g : Wobble(200)) {
      const SE3 T_w_c = g.T_w_b * T_b_c;
      const SE3 T_vo_c(R_vo_w * T_w_c.rotation(), 0.5 * (R_vo_w * T_w_c.translation()));
      outputs.WriteFrame(g.t_ns, T_vo_c * T_b_c.inverse());
    }
    outputs.Finish("ok");
    SequenceRunReport report;
    report.trajectory_path = outputs.Path("trajectory.txt");
    report.wall_s = 1.0;
    return report;
  }
};

// The camera-frame Sim(3) column: with cam0/sensor.yaml it fits the monocular run exactly while
// the body-frame Sim(3) cannot (the lever arm under the run's scale); without one it is unknown.
TEST(Bench, CameraFrameSim3ColumnFitsAMonocularRun) {
  testing::TempDir dir;
  fs::create_directories(dir.Path("gt"));
  WriteTumTrajectory(dir.Path("gt/seqC.txt"), Wobble(200));
  WriteTumTrajectory(dir.Path("gt/seqD.txt"), Wobble(200));
  fs::create_directories(dir.Path("data/seqC/mav0/cam0"));
  fs::create_directories(dir.Path("data/seqD/mav0/cam0"));
  const Eigen::Matrix4d T = CameraInBody().matrix();
  std::ostringstream yaml;
  yaml.precision(17);
  yaml << "%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) yaml << T(r, c) << (r == 3 && c == 3 ? "" : ", ");
  }
  yaml << "]\nrate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
          "intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
          "distortion_model: radial-tangential\ndistortion_coefficients: [0.1, 0.2, 0.3, 0.4]\n";
  dir.Write("data/seqC/mav0/cam0/sensor.yaml", yaml.str());
  BenchOptions options;
  options.datasets = {dir.Path("data/seqC"), dir.Path("data/seqD")};
  options.out_dir = dir.Path("out");
  options.gt_dir = dir.Path("gt");
  options.plots = false;
  options.auto_align = false;
  options.eval.align = AlignMode::kSim3;
  std::ostringstream progress;
  MonocularRunner runner;
  const std::vector<BenchRow> rows = RunBench(options, runner, "test", progress);
  ASSERT_EQ(rows.size(), 2u);
  ASSERT_EQ(rows[0].status, "ok") << rows[0].message;
  EXPECT_LT(rows[0].cam_sim3_pct_of_path, 1e-6);
  EXPECT_GE(rows[0].cam_sim3_pct_of_path, 0.0);
  EXPECT_GT(rows[0].ate_pct_of_path, 100 * 1e-3 / rows[0].path_length_m);  // body frame: > 1 mm
  EXPECT_EQ(rows[1].status, "ok");
  EXPECT_LT(rows[1].cam_sim3_pct_of_path, 0);  // no cam0/sensor.yaml
  const std::string md = ReadFile(dir.Path("out/bench.md"));
  EXPECT_NE(md.find("camera Sim(3) [% of path]"), std::string::npos);
  // bench.csv keeps its columns: the last one is still ate_pct_of_path.
  const std::string csv = ReadFile(dir.Path("out/bench.csv"));
  EXPECT_NE(csv.find(",ate_pct_of_path\n"), std::string::npos);
  EXPECT_EQ(csv.find("cam_sim3"), std::string::npos);
}

// Issue 19: a folder whose run was killed is reported as such, not scored as a good run.
TEST(Bench, KilledRunIsReportedNotScored) {
  testing::TempDir dir;
  fs::create_directories(dir.Path("gt"));
  WriteTumTrajectory(dir.Path("gt/seqA.txt"), Circle(100, 0.0));
  fs::create_directories(dir.Path("data/seqA/mav0/cam0"));
  BenchOptions options;
  options.datasets = {dir.Path("data/seqA")};
  options.out_dir = dir.Path("out");
  options.gt_dir = dir.Path("gt");
  options.plots = false;
  std::ostringstream progress;
  KilledRunner runner;
  const std::vector<BenchRow> rows = RunBench(options, runner, "test", progress);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].status, "failed");
  EXPECT_NE(rows[0].message.find("killed"), std::string::npos) << rows[0].message;
  EXPECT_LT(rows[0].ate_rmse_m, 0);
}

TEST(Bench, FakeRunnerTablesAndFailures) {
  testing::TempDir dir;
  fs::create_directories(dir.Path("gt"));
  WriteTumTrajectory(dir.Path("gt/seqA.txt"), Circle(100, 0.0));
  fs::create_directories(dir.Path("data/seqA_part/mav0/cam0"));
  dir.Write("data/seqA_part/mav0/cam0/data.csv", "#t,f\n1000000000,a.png\n5950000000,b.png\n");
  fs::create_directories(dir.Path("data/broken"));
  fs::create_directories(dir.Path("data/nogt"));
  BenchOptions options;
  options.datasets = {dir.Path("data/seqA_part"), dir.Path("data/broken"), dir.Path("data/nogt")};
  options.out_dir = dir.Path("out");
  options.gt_dir = dir.Path("gt");
  options.plots = false;
  std::ostringstream progress;
  FakeRunner runner;
  const std::vector<BenchRow> rows = RunBench(options, runner, "test", progress);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].status, "ok");
  EXPECT_EQ(rows[0].frames, 100u);
  EXPECT_NEAR(rows[0].ate_rmse_m, 0.01, 1e-6);  // +-0.01 m about the SE3-aligned mean
  EXPECT_NEAR(rows[0].completion, 1.0, 1e-12);
  EXPECT_EQ(rows[0].ms_per_frame, 5.0);
  EXPECT_NEAR(rows[0].realtime_factor, 4.95, 1e-9);
  const double chord_path_m = 99 * 2 * std::sin(0.025);  // 99 chords of 0.05 rad on the unit circle
  EXPECT_NEAR(rows[0].path_length_m, chord_path_m, 1e-9);
  EXPECT_NEAR(rows[0].ate_pct_of_path, 100 * 0.01 / chord_path_m, 5e-5);  // ATE is 0.01 to 1e-6 m
  EXPECT_LT(rows[1].ate_pct_of_path, 0);  // unknown for a failed run
  EXPECT_EQ(rows[1].status, "failed");
  EXPECT_EQ(rows[1].message, "pipeline crashed");
  EXPECT_EQ(rows[2].status, "no ground truth");
  for (const char* f : {"bench.md", "bench.csv", "bench.yaml", "seqA_part/eval.json", "seqA_part/summary.yaml"}) {
    EXPECT_TRUE(fs::exists(dir.Path(std::string("out/") + f))) << f;
  }
  TableReader csv(dir.Path("out/bench.csv"), Delimiter::kComma);
  ASSERT_TRUE(csv.Next());  // header
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.fields()[0], "seqA_part");
  EXPECT_NE(progress.str().find("seq 3/3"), std::string::npos);
}

// A runner whose runs differ by repeat: run k zigzags by amplitude[k-1] and scales the
// trajectory by `scale` (what monocular VO does), and records `mode` in summary.yaml.
class RepeatRunner : public SequenceRunner {
 public:
  RepeatRunner(std::vector<double> amplitude, double scale, std::string mode)
      : amplitude_(std::move(amplitude)), scale_(scale), mode_(std::move(mode)) {}
  std::string Name() const override { return "repeat"; }
  SequenceRunReport Run(const SequenceRunRequest& request) override {
    const int k = calls_++ % static_cast<int>(amplitude_.size());
    YAML::Node options;
    options["run"]["mode"] = mode_;
    RunOutputs outputs(request.out_dir, RunInfo{"fake", "0", "x", request.dataset, options});
    for (auto s : Circle(100, amplitude_[k])) {
      s.T_w_b = SE3(s.T_w_b.rotation(), scale_ * s.T_w_b.translation());
      outputs.WriteFrame(s.t_ns, s.T_w_b);
    }
    outputs.Finish("ok");
    SequenceRunReport report;
    report.trajectory_path = outputs.Path("trajectory.txt");
    report.wall_s = 1.0;
    return report;
  }

 private:
  std::vector<double> amplitude_;
  double scale_;
  std::string mode_;
  int calls_ = 0;
};

TEST(Bench, RepeatsGiveMedianSpreadAverageAndModeAlignment) {
  testing::TempDir dir;
  fs::create_directories(dir.Path("gt"));
  WriteTumTrajectory(dir.Path("gt/V1_01.txt"), Circle(100, 0.0));
  WriteTumTrajectory(dir.Path("gt/seqB.txt"), Circle(100, 0.0));
  fs::create_directories(dir.Path("data/V1_01_synth"));
  fs::create_directories(dir.Path("data/seqB"));
  dir.Write("pub.csv",
            "# test\nmethod,sequence,ate_rmse_m,alignment,source\nDM-VIO,V1_01_easy,0.048,se3,RA-L 2022 Table I\n"
            "Other,V1_01_easy,x,se3,somewhere\n");
  BenchOptions options;
  options.datasets = {dir.Path("data/V1_01_synth"), dir.Path("data/seqB")};
  options.out_dir = dir.Path("out");
  options.gt_dir = dir.Path("gt");
  options.repeats = 3;
  options.plots = false;
  options.progress = false;
  options.published_path = dir.Path("pub.csv");
  std::ostringstream progress;
  // z zigzags of 0.02, 0.06, 0.04 m: the aligned estimate oscillates +-amplitude/2 about the
  // truth, so the per-run ATE is 0.01, 0.03, 0.02: median 0.02, spread 0.01-0.03.
  RepeatRunner vo({0.02, 0.06, 0.04}, 0.5, "vo");
  const std::vector<BenchRow> rows = RunBench(options, vo, "test", progress);
  ASSERT_EQ(rows.size(), 6u);
  for (const BenchRow& r : rows) {
    EXPECT_EQ(r.status, "ok") << r.message;
    EXPECT_EQ(r.align, "sim3");  // monocular: scale 0.5 is aligned away
    EXPECT_EQ(r.mode, "vo");
    EXPECT_NEAR(r.scale_error_pct, 100.0, 1.0);  // Sim(3) scale 2 -> |1 - 2| = 100 %
  }
  EXPECT_TRUE(fs::exists(dir.Path("out/V1_01_synth/run1/summary.yaml")));
  EXPECT_TRUE(fs::exists(dir.Path("out/seqB/run3/eval.json")));
  const std::vector<BenchSummary> summaries = SummarizeRuns(rows);
  ASSERT_EQ(summaries.size(), 2u);
  EXPECT_EQ(summaries[0].runs_ok, 3);
  EXPECT_NEAR(summaries[0].ate_m.median, 0.02, 1e-4);
  EXPECT_NEAR(summaries[0].ate_m.min, 0.01, 1e-4);
  EXPECT_NEAR(summaries[0].ate_m.max, 0.03, 1e-4);
  const std::string md = ReadFile(dir.Path("out/bench.md"));
  EXPECT_NE(md.find("| **average** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| V1_01_synth (V1_01_easy) | 0.0200 | 0.048 | x |"), std::string::npos) << md;
  EXPECT_NE(md.find("DM-VIO (se3): RA-L 2022 Table I"), std::string::npos) << md;
  EXPECT_NE(md.find("0.0100–0.0300"), std::string::npos) << md;
  EXPECT_TRUE(fs::exists(dir.Path("out/bench_summary.csv")));

  // The same trajectories from a "vio" run are aligned in SE(3): the halved scale stays an error.
  options.out_dir = dir.Path("out_vio");
  RepeatRunner vio({0.02, 0.06, 0.04}, 0.5, "vio");
  const std::vector<BenchRow> vio_rows = RunBench(options, vio, "test", progress);
  EXPECT_EQ(vio_rows[0].align, "se3");
  EXPECT_GT(vio_rows[0].ate_rmse_m, 0.2);
  // An explicit alignment overrides the mode.
  options.out_dir = dir.Path("out_explicit");
  options.auto_align = false;
  options.eval.align = AlignMode::kSim3;
  RepeatRunner vio2({0.02, 0.06, 0.04}, 0.5, "vio");
  EXPECT_EQ(RunBench(options, vio2, "test", progress)[0].align, "sim3");
}

TEST(Bench, PublishedResultsFileErrorsNameTheLine) {
  testing::TempDir dir;
  EXPECT_EQ(EurocSequenceFor("V1_01_synth"), "V1_01_easy");
  EXPECT_EQ(EurocSequenceFor("MH05_x"), "MH_05_difficult");
  EXPECT_EQ(EurocSequenceFor("room"), "");
  try {
    LoadPublishedResults(dir.Write("p.csv", "method,sequence,ate_rmse_m,alignment,source\nA,V1_01_easy,abc,se3,s\n"));
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("p.csv:2:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadPublishedResults(dir.Write("q.csv", "A,V1_01_easy,0.1\n")), ParseError);
  const std::string shipped = FindPublishedResults();
  ASSERT_FALSE(shipped.empty()) << "benchmarks/reference/euroc_published.csv not found from the test binary";
  const std::vector<PublishedResult> rows = LoadPublishedResults(shipped);
  EXPECT_GE(rows.size(), 11u);
  for (const PublishedResult& r : rows) {
    EXPECT_FALSE(r.source.empty()) << r.method << " " << r.sequence;
    EXPECT_FALSE(EurocSequenceFor(r.sequence).empty()) << r.sequence;
  }
}

TEST(Bench, GroundTruthLookupByPrefix) {
  testing::TempDir dir;
  for (const char* f : {"V1_01_easy.txt", "V1_01_easy_vicon2gt.txt", "V1_01_easy_vicon2gt.csv", "V1_02_medium.csv",
                        "V1_02_medium.txt"}) {
    dir.Write(std::string("gt/") + f, "");
  }
  EXPECT_EQ(fs::path(FindByPrefix(dir.Path("gt"), "V1_01_easy_head")).filename(), "V1_01_easy.txt");
  EXPECT_EQ(fs::path(FindByPrefix(dir.Path("gt"), "V1_01")).filename(), "V1_01_easy.txt");
  EXPECT_EQ(fs::path(FindByPrefix(dir.Path("gt"), "V1_02_medium")).filename(), "V1_02_medium.txt");
  EXPECT_EQ(FindByPrefix(dir.Path("gt"), "MH_01"), "");
  EXPECT_EQ(SequenceName("/a/b/V1_01_easy_head/mav0"), "V1_01_easy_head");
  EXPECT_EQ(SequenceName("/a/b/V1_01_easy_head/"), "V1_01_easy_head");
  dir.Write("seq/mav0/gt0/data.csv", "");
  EXPECT_EQ(FindGroundTruth(dir.Path("seq"), dir.Path("gt")), dir.Path("seq/mav0/gt0/data.csv"));
}

std::string DvioBinary() {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string path = std::string(bin ? bin : "") + "/dvio";
  return bin && fs::exists(path) ? path : std::string();
}

TEST(EvalCommand, LastLineIsAteRmseAndMatchesEvo) {
  const std::string dvio = DvioBinary();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  DVIO_REQUIRE_DATA(gt, "euroc/groundtruth/V1_01_easy.txt");
  DVIO_REQUIRE_DATA(est, "estimates/vins_mono/V1_01.tum");
  testing::TempDir dir;
  std::string out;
  ASSERT_EQ(RunShell(dvio + " eval --gt '" + gt + "' --est '" + est + "' --json '" + dir.Path("e.json") + "'", &out), 0)
      << out;
  const size_t last = out.find_last_of('\n', out.size() - 2);
  const std::string last_line = out.substr(last + 1);
  ASSERT_EQ(last_line.rfind("ate_rmse_m: ", 0), 0u) << last_line;
  EXPECT_NEAR(std::stod(last_line.substr(12)), 0.12527496313116535, 1e-5);
  EXPECT_TRUE(fs::exists(dir.Path("e.json")));
  EXPECT_NE(RunShell(dvio + " eval --gt '" + gt + "' --est '" + dir.Write("bad.txt", "1 2 3\n") + "'", &out), 0);
  EXPECT_NE(out.find("bad.txt:1:"), std::string::npos) << out;
  EXPECT_NE(RunShell(dvio + " eval --gt '" + gt + "' --est '" + est + "' --align affine", &out), 0);
}

}  // namespace
}  // namespace dvio
