// dvio bench machinery with a fake runner (the pipeline is not needed to test the table),
// ground-truth lookup, and `dvio eval` as a program (its last line and its errors).
#include "dvio/benchmarks/harness/bench.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/text_parsing.h"
#include "tests/io/temp_files.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

namespace fs = std::filesystem;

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

// Runs a command, returns its exit status and stdout+stderr.
int RunCommand(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  output->clear();
  while (size_t n = fread(buffer, 1, sizeof(buffer), pipe)) output->append(buffer, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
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
  ASSERT_EQ(RunCommand(dvio + " eval --gt '" + gt + "' --est '" + est + "' --json '" + dir.Path("e.json") + "'", &out), 0)
      << out;
  const size_t last = out.find_last_of('\n', out.size() - 2);
  const std::string last_line = out.substr(last + 1);
  ASSERT_EQ(last_line.rfind("ate_rmse_m: ", 0), 0u) << last_line;
  EXPECT_NEAR(std::stod(last_line.substr(12)), 0.12527496313116535, 1e-5);
  EXPECT_TRUE(fs::exists(dir.Path("e.json")));
  EXPECT_NE(RunCommand(dvio + " eval --gt '" + gt + "' --est '" + dir.Write("bad.txt", "1 2 3\n") + "'", &out), 0);
  EXPECT_NE(out.find("bad.txt:1:"), std::string::npos) << out;
  EXPECT_NE(RunCommand(dvio + " eval --gt '" + gt + "' --est '" + est + "' --align affine", &out), 0);
}

}  // namespace
}  // namespace dvio
