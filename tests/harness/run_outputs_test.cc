// RunOutputs: every file of the contract, flushed per frame, summary on normal and
// abnormal ends.
#include "dvio/benchmarks/harness/run_outputs.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dvio/io/ground_truth.h"
#include "dvio/io/number_format.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

RunInfo Info() {
  RunInfo info;
  info.command = "dvio test";
  info.version = "0.1.0";
  info.git_revision = "abc1234";
  info.dataset = "/data/V1_01";
  info.options["tracker"]["levels"] = 4;
  info.options["imu"] = true;
  return info;
}

TEST(RunOutputs, WritesTheWholeContract) {
  testing::TempDir dir;
  const std::string out = dir.Path("run/a");
  {
    RunOutputs outputs(out, Info());
    const SE3 T(SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
    outputs.WriteFrame(1403715274302140000LL, T);
    // Flushed per frame: readable while the run goes on.
    EXPECT_EQ(ReadTrajectory(outputs.Path("trajectory.txt")).states.size(), 1u);
    outputs.WriteFrame(1403715274352140000LL, T);
    outputs.WriteKeyframe(1403715274302140000LL, T);
    outputs.WriteTiming(1403715274302140000LL, 12.5, {{"track", 10.0}, {"map", 2.5}});
    outputs.WriteTiming(1403715274352140000LL, 11.0, {{"track", 9.0}, {"map", 2.0}});
    EXPECT_THROW(outputs.WriteTiming(1, 1.0, {{"other", 1.0}}), std::invalid_argument);
    outputs.WriteMap({Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)}, {10, 200});
    outputs.SetCount("frames", 2);
    outputs.AddCount("keyframes");
    outputs.SetResult("ate_rmse_m", "0.1");
    outputs.Finish("ok");
  }
  const Trajectory t = ReadTrajectory(out + "/trajectory.txt");
  ASSERT_EQ(t.states.size(), 2u);
  EXPECT_EQ(t.states[1].t_ns, 1403715274352140000LL);
  EXPECT_EQ(ReadTrajectory(out + "/keyframes.txt").states.size(), 1u);
  EXPECT_EQ(Slurp(out + "/timing.csv"), "t_ns,total_ms,track_ms,map_ms\n1403715274302140000,12.5,10,2.5\n"
                                        "1403715274352140000,11,9,2\n");
  const std::string ply = Slurp(out + "/map.ply");
  EXPECT_NE(ply.find("element vertex 2"), std::string::npos);
  EXPECT_NE(ply.find("4 5 6 200 200 200"), std::string::npos);
  const YAML::Node summary = YAML::LoadFile(out + "/summary.yaml");
  EXPECT_EQ(summary["exit_status"].as<std::string>(), "ok");
  EXPECT_EQ(summary["git_revision"].as<std::string>(), "abc1234");
  EXPECT_EQ(summary["version"].as<std::string>(), "0.1.0");
  EXPECT_EQ(summary["counts"]["frames"].as<int>(), 2);
  EXPECT_EQ(summary["counts"]["keyframes"].as<int>(), 1);
  EXPECT_EQ(summary["counts"]["map_points"].as<int>(), 2);
  EXPECT_EQ(summary["options"]["tracker"]["levels"].as<int>(), 4);
  EXPECT_GE(summary["wall_time_s"].as<double>(), 0.0);
  EXPECT_EQ(summary["results"]["ate_rmse_m"].as<std::string>(), "0.1");
}

TEST(RunOutputs, FinalKeyframesReplaceTheOnlineOnesAndTheMapCarriesHostAndDepth) {
  testing::TempDir dir;
  const std::string out = dir.Path("run");
  {
    RunOutputs outputs(out, Info());
    const SE3 T(SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
    outputs.WriteKeyframe(1000000000LL, T);
    outputs.WriteKeyframe(2000000000LL, T);
    outputs.WriteKeyframe(3000000000LL, T);
    outputs.RewriteKeyframes({{1000000000LL, SE3()}, {2000000000LL, T}});
    EXPECT_THROW(outputs.WriteMap({Eigen::Vector3d(1, 2, 3)}, {10}, {0, 1}), std::invalid_argument);
    outputs.WriteMap({Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)}, {10, 200}, {0, 1}, {2.5, 0.75});
    outputs.Finish("ok");
  }
  const Trajectory k = ReadTrajectory(out + "/keyframes.txt");
  ASSERT_EQ(k.states.size(), 2u);
  EXPECT_LT(k.states[0].T_w_b.translation().norm(), 1e-12);
  EXPECT_NEAR(k.states[1].T_w_b.translation().z(), 3.0, 1e-9);
  const std::string ply = Slurp(out + "/map.ply");
  EXPECT_NE(ply.find("property int host_keyframe\nproperty float depth\nend_header"), std::string::npos) << ply;
  EXPECT_NE(ply.find("4 5 6 200 200 200 1 0.75\n"), std::string::npos) << ply;
}

// map.ply's vertex lines are formatted through a stack buffer; they must be the bytes of the
// stream insertions they replaced (FormatDouble's shortest round-trip text, the integers in
// decimal) for a large map with negative, tiny and large values and with each optional
// column left out.
TEST(RunOutputs, MapLinesAreTheStreamFormattedText) {
  const testing::TempDir temp;
  std::vector<Eigen::Vector3d> p;
  std::vector<uint8_t> grey;
  std::vector<int> host;
  std::vector<double> depth;
  uint64_t x = 88172645463325252ull;  // xorshift: a fixed sequence
  auto next = [&]() {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return x;
  };
  for (int i = 0; i < 6000; ++i) {
    const double scale = std::ldexp(1.0, static_cast<int>(next() % 60) - 30);
    p.emplace_back((static_cast<double>(next() % 2000001) - 1e6) * scale, -1.0 / (1 + i), 1e-300 * i);
    grey.push_back(static_cast<uint8_t>(next() % 256));
    host.push_back(static_cast<int>(next() % 3000000) - 1000000);
    depth.push_back(static_cast<double>(next() % 1000) / 7.0);
  }
  for (int columns = 0; columns < 4; ++columns) {
    const std::string out = temp.Path("run" + std::to_string(columns));
    std::vector<uint8_t> g = columns >= 1 ? grey : std::vector<uint8_t>{};
    std::vector<int> h = columns >= 2 ? host : std::vector<int>{};
    std::vector<double> d = columns >= 3 ? depth : std::vector<double>{};
    {
      RunOutputs outputs(out, Info());
      outputs.WriteMap(p, g, h, d);
      outputs.Finish("ok");
    }
    std::ostringstream want;
    for (size_t i = 0; i < p.size(); ++i) {
      want << FormatDouble(p[i].x()) << ' ' << FormatDouble(p[i].y()) << ' ' << FormatDouble(p[i].z());
      if (!g.empty()) want << ' ' << int{g[i]} << ' ' << int{g[i]} << ' ' << int{g[i]};
      if (!h.empty()) want << ' ' << h[i];
      if (!d.empty()) want << ' ' << FormatDouble(d[i]);
      want << '\n';
    }
    const std::string ply = Slurp(out + "/map.ply");
    const size_t body = ply.find("end_header\n");
    ASSERT_NE(body, std::string::npos);
    EXPECT_GT(want.str().size(), 2u * 65536u);
    EXPECT_EQ(ply.substr(body + 11), want.str()) << "columns " << columns;
  }
}

TEST(RunOutputs, SummarySaysAbortedWhenUnwound) {
  testing::TempDir dir;
  try {
    RunOutputs outputs(dir.Path("r"), Info());
    EXPECT_EQ(YAML::LoadFile(dir.Path("r/summary.yaml"))["exit_status"].as<std::string>(), "running");
    outputs.WriteFrame(1, SE3());
    throw std::runtime_error("tracking exploded");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(YAML::LoadFile(dir.Path("r/summary.yaml"))["exit_status"].as<std::string>(), "aborted");
  EXPECT_EQ(ReadTrajectory(dir.Path("r/trajectory.txt")).states.size(), 1u);
}

TEST(RunOutputs, TimingColumnsGetTheUnitOnce) {
  testing::TempDir dir;
  {
    RunOutputs run(dir.Path("r"), Info());
    run.WriteTiming(1, 3.0, {{"preprocess_ms", 1.0}, {"track", 2.0}});
    run.Finish("ok");
  }
  const std::string timing = Slurp(dir.Path("r/timing.csv"));
  EXPECT_EQ(timing.substr(0, timing.find('\n')), "t_ns,total_ms,preprocess_ms,track_ms");
}

TEST(RunOutputs, UnwritableFolderIsAClearError) {
  testing::TempDir dir;
  const std::string file = dir.Write("plainfile", "x");
  EXPECT_THROW(RunOutputs(file + "/sub", Info()), std::runtime_error);
}

// Issue 19: a run owns its folder. An earlier run's outputs (contract files and whatever
// its manifest listed) are removed; the user's own files stay.
TEST(RunOutputs, NewRunClearsTheEarlierRunsFilesAndKeepsTheUsers) {
  testing::TempDir dir;
  const std::string out = dir.Path("r");
  {
    RunOutputs first(out, Info());
    first.WriteFrame(1, SE3());
    first.WriteMap({Eigen::Vector3d(1, 2, 3)});
    std::ofstream(first.Path("extra_plot.csv")) << "x\n";
    first.RegisterFile("extra_plot.csv");
    first.Finish("ok");
  }
  dir.Write("r/notes.txt", "mine");
  const std::string first_id = YAML::LoadFile(out + "/summary.yaml")["run_id"].as<std::string>();
  ASSERT_TRUE(std::filesystem::exists(out + "/map.ply"));
  {
    RunOutputs second(out, Info());
    EXPECT_NE(second.run_id(), first_id);
    EXPECT_FALSE(std::filesystem::exists(out + "/map.ply"));         // contract file of the earlier run
    EXPECT_FALSE(std::filesystem::exists(out + "/extra_plot.csv"));  // listed in its manifest
    EXPECT_TRUE(std::filesystem::exists(out + "/notes.txt"));        // not a run's file
    const std::string traj = Slurp(out + "/trajectory.txt");  // the header only, no pose
    EXPECT_EQ(traj.find('#'), 0u);
    EXPECT_EQ(traj.find('\n'), traj.size() - 1) << traj;
    second.Finish("ok");
  }
  const RunStatus status = ReadRunStatus(out);
  EXPECT_EQ(status.exit_status, "ok");
  EXPECT_TRUE(status.stale.empty()) << status.stale.front();
  EXPECT_EQ(status.pid, static_cast<int64_t>(getpid()));
}

TEST(RunOutputs, ReadRunStatusNamesFilesNotFromThisRun) {
  testing::TempDir dir;
  const std::string out = dir.Path("r");
  {
    RunOutputs run(out, Info());
    run.WriteFrame(1, SE3());
    run.Finish("ok");
  }
  EXPECT_TRUE(ReadRunStatus(out).stale.empty());
  // Someone else's map.ply appears, and the trajectory is changed after the run ended.
  dir.Write("r/map.ply", "ply\n");
  std::ofstream(out + "/trajectory.txt", std::ios::app) << "2 0 0 0 0 0 0 1\n";
  const RunStatus status = ReadRunStatus(out);
  ASSERT_EQ(status.stale.size(), 2u);
  EXPECT_NE(status.stale[0].find("trajectory.txt"), std::string::npos) << status.stale[0];
  EXPECT_NE(status.stale[1].find("map.ply: not written by this run"), std::string::npos) << status.stale[1];
}

TEST(RunOutputs, ARunningSummaryWhoseProcessIsGoneIsKilled) {
  testing::TempDir dir;
  const std::string out = dir.Path("r");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The child starts a run and dies without unwinding (as under SIGKILL).
    RunOutputs run(out, Info());
    run.WriteFrame(1, SE3());
    std::_Exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_EQ(YAML::LoadFile(out + "/summary.yaml")["exit_status"].as<std::string>(), "running");
  const RunStatus run = ReadRunStatus(out);
  EXPECT_EQ(run.exit_status, "killed") << run.message;
  EXPECT_EQ(run.pid, static_cast<int64_t>(child));
  EXPECT_TRUE(run.stale.empty()) << run.stale.front();  // a killed run's files grew after its summary
  // A live run (this process) stays "running".
  RunOutputs live(dir.Path("live"), Info());
  EXPECT_EQ(ReadRunStatus(dir.Path("live")).exit_status, "running");
  live.Finish("ok");
}

TEST(RunOutputs, UpdateRunSummaryKeepsCountsAndRemeasuresFiles) {
  testing::TempDir dir;
  const std::string out = dir.Path("r");
  {
    RunOutputs run(out, Info());
    run.SetCount("frames", 7);
    run.Finish("aborted", "generic");
  }
  UpdateRunSummary(out, "aborted", "cam0/data.csv:12: image missing", {{"signal", "none"}});
  const YAML::Node s = YAML::LoadFile(out + "/summary.yaml");
  EXPECT_EQ(s["message"].as<std::string>(), "cam0/data.csv:12: image missing");
  EXPECT_EQ(s["counts"]["frames"].as<int>(), 7);
  EXPECT_EQ(s["results"]["signal"].as<std::string>(), "none");
  EXPECT_TRUE(ReadRunStatus(out).stale.empty());
}

}  // namespace
}  // namespace dvio
