// `dvio run --mode vo` as a program on a small rendered ASL folder with a black frame: the
// loss is reported in summary.yaml and log.txt, the run re-initializes, and trajectory.txt
// keeps the poses before the loss (issue 7, "tracking loss ... reported in the run's summary
// and log"); keyframes.txt holds every keyframe's final pose and map.ply each point's host
// and depth, consistent with it (issue 13). Runs through ctest (DVIO_BIN_DIR); skipped
// otherwise.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <thread>

#include <cstdio>
#include <cstdlib>
#include <fcntl.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <vector>

#include "tests/frontend/room_sequence.h"
#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

namespace dvio {
namespace {

namespace fs = std::filesystem;

using testing::CountPoses;
using testing::DvioProgram;
using testing::kT0;
using testing::Pose;
using testing::ReadAll;
using testing::RunProgram;
using testing::WriteRoomGroundTruth;
using testing::WriteRoomSequence;
using testing::WriteStaticImu;

// Starts `dvio run --mode vo` on `seq` into `out_dir` as a child process (stdout and stderr
// to `log`) and returns once trajectory.txt holds `min_poses` poses (or after 120 s).
pid_t StartRunUntilPoses(const std::string& dvio, const std::string& seq, const std::string& config,
                         const std::string& out_dir, const std::string& log, int min_poses) {
  const pid_t child = fork();
  if (child == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    execl(dvio.c_str(), dvio.c_str(), "run", "--dataset", seq.c_str(), "--mode", "vo", "--out", out_dir.c_str(),
          "--width", "376", "--height", "240", "--config", config.c_str(), "--no-progress", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (child > 0 && CountPoses(out_dir + "/trajectory.txt") < min_poses &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return child;
}

// Fields of one csv row (empty fields kept).
std::vector<std::string> SplitCsv(const std::string& row) {
  std::vector<std::string> f;
  std::stringstream ss(row);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}

TEST(RunCommandTest, BlackFrameLossInSummaryAndLogTrajectoryKept) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 80, kBlack = 40;
  const int64_t t0 = kT0;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false, kBlack);
  std::string out;
  ASSERT_EQ(RunProgram(dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --out '" + dir.Path("out") +
                    "' --width 376 --height 240 --config '" + config + "' --no-progress",
                &out),
            0)
      << out;
  const std::string summary = ReadAll(dir.Path("out/summary.yaml"));
  const std::string black_t = std::to_string(t0 + kBlack * 50'000'000LL);
  EXPECT_NE(summary.find("tracking_losses: 1"), std::string::npos) << summary;
  EXPECT_NE(summary.find("initializations: 2"), std::string::npos) << summary;
  EXPECT_NE(summary.find(black_t + ": tracking"), std::string::npos) << summary;
  const std::string log = ReadAll(dir.Path("out/log.txt"));
  EXPECT_NE(log.find("t_ns " + black_t), std::string::npos) << log;
  EXPECT_NE(log.find("lost"), std::string::npos) << log;
  // trajectory.txt: every frame before the black one, none at it, poses again after re-init.
  std::ifstream traj(dir.Path("out/trajectory.txt"));
  std::string line;
  int before = 0, at = 0, after = 0;
  while (std::getline(traj, line)) {
    if (line.empty() || line[0] == '#') continue;
    const double t_s = std::stod(line.substr(0, line.find(' ')));
    const double k = (t_s - 1e-9 * static_cast<double>(t0)) / 0.05;
    if (k < kBlack - 0.5) ++before;
    else if (k < kBlack + 0.5) ++at;
    else ++after;
  }
  EXPECT_EQ(before, kBlack);
  EXPECT_EQ(at, 0);
  EXPECT_GT(after, 0);

  // segments.csv (issue 17): the re-initialized part is a segment of its own, starting after
  // the loss; frames.csv's last column names each pose's segment.
  std::ifstream seg_in(dir.Path("out/segments.csv"));
  std::vector<std::string> seg_rows;
  while (std::getline(seg_in, line)) seg_rows.push_back(line);
  ASSERT_EQ(seg_rows.size(), 3u) << ReadAll(dir.Path("out/segments.csv"));
  EXPECT_EQ(seg_rows[0], "segment,first_frame_id,first_t_ns,cause,loss_t_ns");
  EXPECT_EQ(seg_rows[1], "0,0," + std::to_string(t0) + ",start,-1");
  EXPECT_EQ(seg_rows[2].rfind("1,", 0), 0u) << seg_rows[2];
  EXPECT_NE(seg_rows[2].find(",reinit_after_loss," + black_t), std::string::npos) << seg_rows[2];
  const int64_t seg1_t = std::stoll(seg_rows[2].substr(seg_rows[2].find(',', 2) + 1));
  EXPECT_GT(seg1_t, t0 + kBlack * 50'000'000LL);
  EXPECT_NE(summary.find("segments: 2"), std::string::npos) << summary;
  {
    std::ifstream fc(dir.Path("out/frames.csv"));
    std::getline(fc, line);
    const std::vector<std::string> header = SplitCsv(line);
    const size_t col = std::find(header.begin(), header.end(), "segment") - header.begin();
    ASSERT_LT(col, header.size()) << line;
    EXPECT_EQ(header.back(), "health");
    int in0 = 0, in1 = 0, none = 0;
    while (std::getline(fc, line)) {
      const std::vector<std::string> row = SplitCsv(line);
      ASSERT_GT(row.size(), col) << line;
      const std::string s = row[col];
      in0 += s == "0";
      in1 += s == "1";
      none += s == "-1";
    }
    EXPECT_EQ(in0, kBlack);
    EXPECT_EQ(in1, after);
    EXPECT_EQ(in0 + in1 + none, kFrames);
  }
  // dvio eval --per-segment against the rendered poses: each segment aligned on its own is
  // never worse than one alignment over both (a superset of the freedoms), and good here.
  {
    const std::string gt_path = WriteRoomGroundTruth(dir, kFrames);
    auto ate = [](const std::string& text) {
      const size_t at = text.rfind("ate_rmse_m: ");
      return at == std::string::npos ? -1.0 : std::stod(text.substr(at + 12));
    };
    std::string whole_out, seg_out;
    ASSERT_EQ(RunProgram(dvio + " eval --gt '" + gt_path + "' --est '" + dir.Path("out/trajectory.txt") +
                             "' --align sim3",
                         &whole_out),
              0)
        << whole_out;
    ASSERT_EQ(RunProgram(dvio + " eval --gt '" + gt_path + "' --est '" + dir.Path("out/trajectory.txt") +
                             "' --align sim3 --per-segment",
                         &seg_out),
              0)
        << seg_out;
    EXPECT_NE(seg_out.find("segments: 2\nsegments_evaluated: 2\n"), std::string::npos) << seg_out;
    EXPECT_NE(seg_out.find("align: sim3 per segment"), std::string::npos) << seg_out;
    EXPECT_NE(seg_out.find("segment_1: poses " + std::to_string(after)), std::string::npos) << seg_out;
    const double whole = ate(whole_out), per_segment = ate(seg_out);
    EXPECT_GT(per_segment, 0.0);
    EXPECT_LE(per_segment, whole * (1 + 1e-9)) << whole_out << seg_out;
    EXPECT_LT(per_segment, 0.02) << seg_out;  // path ~1.5 m: under 1.5 % of it
  }

  // keyframes.txt: the final pose of every keyframe (as many as summary's count, at keyframe
  // frames of frames.csv), in id order; map.ply: each point's host (a keyframes.txt row) and
  // its depth in that host, consistent with the host's final pose (body = camera here).
  std::vector<std::pair<double, SE3>> kfs;
  std::ifstream kf_in(dir.Path("out/keyframes.txt"));
  while (std::getline(kf_in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream w(line);
    double t, x, y, z, qx, qy, qz, qw;
    w >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    kfs.emplace_back(t, SE3(SO3(Eigen::Quaterniond(qw, qx, qy, qz)), Eigen::Vector3d(x, y, z)));
  }
  EXPECT_NE(summary.find("keyframes: " + std::to_string(kfs.size()) + "\n"), std::string::npos) << summary;
  std::ifstream frames_csv(dir.Path("out/frames.csv"));
  std::getline(frames_csv, line);
  size_t keyframe_rows = 0;
  while (std::getline(frames_csv, line)) {  // t_ns,state,keyframe,...
    const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1);
    keyframe_rows += line.substr(c2 + 1, line.find(',', c2 + 1) - c2 - 1) == "1";
  }
  EXPECT_EQ(keyframe_rows, kfs.size());
  for (size_t i = 1; i < kfs.size(); ++i) EXPECT_LT(kfs[i - 1].first, kfs[i].first) << "keyframes in id order";
  std::ifstream ply(dir.Path("out/map.ply"));
  std::vector<std::string> properties;
  size_t vertices = 0;
  while (std::getline(ply, line) && line != "end_header") {
    std::istringstream w(line);
    std::string a, b, c;
    w >> a >> b >> c;
    if (a == "property") properties.push_back(c);
    if (a == "element") vertices = std::stoul(c);
  }
  ASSERT_EQ(properties, (std::vector<std::string>{"x", "y", "z", "red", "green", "blue", "host_keyframe", "depth"}));
  ASSERT_GT(vertices, 300u);
  size_t checked = 0, consistent = 0;
  while (std::getline(ply, line)) {
    std::istringstream w(line);
    double x, y, z, depth;
    int r, g, b, host;
    w >> x >> y >> z >> r >> g >> b >> host >> depth;
    ASSERT_GE(host, 0);
    ASSERT_LT(host, static_cast<int>(kfs.size()));
    ++checked;
    const double z_host = (kfs[host].second.inverse() * Eigen::Vector3d(x, y, z)).z();
    consistent += std::abs(z_host - depth) < 1e-4 * depth + 1e-6;
  }
  EXPECT_EQ(checked, vertices);
  EXPECT_EQ(consistent, checked) << "map depths agree with the final host poses";
}

// Issue 19: a run that fails at open into the folder of an earlier good run must not leave
// that run's "ok" summary (or its map) behind.
TEST(RunCommandTest, FailureAtOpenReplacesAnEarlierRunsOkSummary) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  dir.Write("out/summary.yaml", "exit_status: ok\nmessage: ''\ncounts: {frames: 100}\n");
  dir.Write("out/map.ply", "ply\n");
  dir.Write("out/mine.txt", "a user's file");
  std::string out;
  const int rc = RunProgram(dvio + " run --dataset '" + dir.Path("nowhere/mav0") + "' --mode vo --out '" +
                                dir.Path("out") + "' --no-progress",
                            &out);
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1) << out;
  const YAML::Node s = YAML::LoadFile(dir.Path("out/summary.yaml"));
  EXPECT_EQ(s["exit_status"].as<std::string>(), "failed");
  EXPECT_NE(s["message"].as<std::string>().find("nowhere"), std::string::npos) << s["message"].as<std::string>();
  EXPECT_FALSE(fs::exists(dir.Path("out/map.ply")));
  EXPECT_TRUE(fs::exists(dir.Path("out/mine.txt")));
}

// SIGINT: the frame finishes, every output is written, the summary says interrupted, exit
// 130; the trajectory holds exactly the frames the summary counts.
TEST(RunCommandTest, SigintWritesEveryOutputAndExits130) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 80;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  const std::string out_dir = dir.Path("out"), log = dir.Path("run.log");
  // Interrupt once the run has settled some poses after initialization.
  const pid_t child = StartRunUntilPoses(dvio, dir.Path("seq/mav0"), config, out_dir, log, 15);
  ASSERT_GT(child, 0) << "fork failed";
  ASSERT_EQ(kill(child, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << ReadAll(log);
  EXPECT_EQ(WEXITSTATUS(status), 130) << ReadAll(log);
  const YAML::Node s = YAML::LoadFile(out_dir + "/summary.yaml");
  EXPECT_EQ(s["exit_status"].as<std::string>(), "interrupted");
  EXPECT_EQ(s["results"]["signal"].as<std::string>(), "SIGINT");
  const int frames = s["counts"]["frames"].as<int>();
  EXPECT_LT(frames, kFrames) << "the run ended before the signal: make the sequence longer";
  EXPECT_EQ(CountPoses(out_dir + "/trajectory.txt"), s["counts"]["frames_with_pose"].as<int>());
  EXPECT_TRUE(fs::exists(out_dir + "/map.ply"));
  EXPECT_NE(s["results"]["ended_early"].as<std::string>("").find("stop requested"), std::string::npos);
}

// SIGKILL (no handler, no unwinding): every frame the run finished (a frames.csv row with a
// pose) is in trajectory.txt, every trajectory line is whole, segments.csv has the first
// segment, summary.yaml still says "running" and `dvio eval` reports the run as killed.
TEST(RunCommandTest, SigkillKeepsEveryFinishedFrame) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 80;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  const std::string out_dir = dir.Path("out"), log = dir.Path("run.log");
  const pid_t child = StartRunUntilPoses(dvio, dir.Path("seq/mav0"), config, out_dir, log, 25);
  ASSERT_GT(child, 0) << "fork failed";
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before the kill: make the sequence longer\n" << ReadAll(log);
  const YAML::Node s = YAML::LoadFile(out_dir + "/summary.yaml");
  EXPECT_EQ(s["exit_status"].as<std::string>(), "running");
  // trajectory.txt: whole lines only (t x y z qx qy qz qw), their times.
  std::set<std::string> traj_t;
  std::ifstream traj(out_dir + "/trajectory.txt");
  for (std::string line; std::getline(traj, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream w(line);
    double v[8];
    for (double& x : v) ASSERT_TRUE(static_cast<bool>(w >> x)) << "partial line '" << line << "'";
    traj_t.insert(line.substr(0, line.find(' ')));
  }
  EXPECT_GE(traj_t.size(), 25u);
  // Every posed frames.csv row (segment column >= 0) is in the trajectory.
  std::ifstream fc(out_dir + "/frames.csv");
  std::string header;
  std::getline(fc, header);
  const std::vector<std::string> columns = SplitCsv(header);
  const size_t segment_col = std::find(columns.begin(), columns.end(), "segment") - columns.begin();
  ASSERT_LT(segment_col, columns.size()) << header;
  int posed_rows = 0, missing = 0;
  for (std::string line; std::getline(fc, line);) {
    const std::vector<std::string> f = SplitCsv(line);
    if (f.size() <= segment_col || f[segment_col] == "-1") continue;
    ++posed_rows;
    std::ostringstream t;
    t.precision(9);
    t << std::fixed << 1e-9 * static_cast<double>(std::stoll(f[0]));
    missing += traj_t.count(t.str()) ? 0 : 1;
  }
  EXPECT_GE(posed_rows, 24);
  EXPECT_EQ(missing, 0) << "frames.csv rows with a pose missing from trajectory.txt";
  EXPECT_NE(ReadAll(out_dir + "/segments.csv").find("\n0,0,"), std::string::npos);
  std::string eval_out;
  RunProgram(dvio + " eval --gt '" + WriteRoomGroundTruth(dir, kFrames) + "' --est '" + out_dir + "/trajectory.txt'",
             &eval_out);
  EXPECT_NE(eval_out.find("run_status: killed"), std::string::npos) << eval_out;
}

// An abort mid-run under --strict (a frame with three channels): the summary carries the error text with
// the item's file:line and the counts so far; the trajectory before it is kept.
TEST(RunCommandTest, AbortMidRunKeepsCountsAndNamesTheItem) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 40, kBad = 30;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  const int64_t t_bad = kT0 + kBad * 50'000'000LL;
  const std::string bad_png = dir.Path("seq/mav0/cam0/data/" + std::to_string(t_bad) + ".png");
  cv::Mat grey = cv::imread(bad_png, cv::IMREAD_UNCHANGED), colour;
  ASSERT_FALSE(grey.empty());
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(cv::imwrite(bad_png, colour));
  std::string out;
  const int rc = RunProgram(dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --out '" +
                                dir.Path("out") + "' --width 376 --height 240 --config '" + config +
                                "' --no-progress --strict",
                            &out);
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1) << out;
  const YAML::Node s = YAML::LoadFile(dir.Path("out/summary.yaml"));
  EXPECT_EQ(s["exit_status"].as<std::string>(), "aborted");
  const std::string message = s["message"].as<std::string>();
  // The csv row of frame kBad is line kBad + 2 (header, 1-based).
  EXPECT_NE(message.find("cam0/data.csv:" + std::to_string(kBad + 2)), std::string::npos) << message;
  EXPECT_NE(message.find("3 channel(s)"), std::string::npos) << message;
  const int with_pose = s["counts"]["frames_with_pose"].as<int>(-1);
  EXPECT_GT(with_pose, 0);
  EXPECT_LE(s["counts"]["frames"].as<int>(-1), kBad);
  EXPECT_EQ(CountPoses(dir.Path("out/trajectory.txt")), with_pose);
  // The frame it stopped at: the last one written, before the bad item's row.
  EXPECT_NE(s["results"]["last_settled_frame"].as<std::string>("").find("cam0/data.csv:"), std::string::npos);
}

// Issue 17: one bad item never ends a run. Each kind of bad item (a missing image, a
// truncated PNG, a frame of the wrong size, one with three channels, a duplicated csv row,
// two swapped rows, a NaN IMU row in a VO run) is dropped, logged with file:line and
// counted by cause; --strict fails at the first one, naming it.
TEST(RunCommandTest, BadItemsAreSkippedAndCountedStrictFails) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 44;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  const int64_t t0 = kT0;
  auto png = [&](int k) { return dir.Path("seq/mav0/cam0/data/" + std::to_string(t0 + k * 50'000'000LL) + ".png"); };
  fs::remove(png(30));                                                   // missing
  fs::resize_file(png(32), 200);                                         // truncated
  cv::Mat img = cv::imread(png(34), cv::IMREAD_UNCHANGED), other;
  cv::resize(img, other, cv::Size(188, 120));
  ASSERT_TRUE(cv::imwrite(png(34), other));                              // wrong size
  cv::cvtColor(cv::imread(png(36), cv::IMREAD_UNCHANGED), other, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(cv::imwrite(png(36), other));                              // three channels
  // data.csv: row of frame 38 duplicated, rows of frames 40 and 41 swapped.
  std::ifstream in(dir.Path("seq/mav0/cam0/data.csv"));
  std::vector<std::string> rows;
  for (std::string line; std::getline(in, line);) rows.push_back(line);
  in.close();
  std::swap(rows[1 + 40], rows[1 + 41]);
  rows.insert(rows.begin() + 1 + 38 + 1, rows[1 + 38]);
  std::ofstream csv(dir.Path("seq/mav0/cam0/data.csv"));
  for (const std::string& r : rows) csv << r << "\n";
  csv.close();
  WriteStaticImu(dir, kFrames, /*nan_row=*/100);
  const std::string base = dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --width 376 --height 240 "
                           "--config '" + config + "' --no-progress --out '";
  std::string out;
  const int rc = RunProgram(base + dir.Path("out") + "'", &out);
  ASSERT_TRUE(WIFEXITED(rc));
  ASSERT_EQ(WEXITSTATUS(rc), 0) << out;
  const YAML::Node s = YAML::LoadFile(dir.Path("out/summary.yaml"));
  EXPECT_EQ(s["exit_status"].as<std::string>(), "ok");
  const YAML::Node skipped = s["skipped"];
  EXPECT_EQ(skipped["missing_image"].as<int>(0), 1) << out;
  EXPECT_EQ(skipped["unreadable_image"].as<int>(0), 1) << out;
  EXPECT_EQ(skipped["image_size"].as<int>(0), 1) << out;
  EXPECT_EQ(skipped["image_type"].as<int>(0), 1) << out;
  EXPECT_EQ(skipped["image_row"].as<int>(0), 2) << out;  // the duplicate and the out-of-order row
  EXPECT_EQ(skipped["imu_row"].as<int>(0), 1) << out;
  EXPECT_EQ(s["counts"]["frames"].as<int>(), kFrames - 5) << out;  // 44 - missing, truncated, size, type, swapped
  EXPECT_GT(s["counts"]["frames_with_pose"].as<int>(), 30);
  const std::string log = ReadAll(dir.Path("out/log.txt"));
  EXPECT_NE(log.find("skipped (image_type): " + dir.Path("seq/mav0") + "/cam0/data.csv:" + std::to_string(36 + 2)),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("imu0/data.csv:" + std::to_string(100 + 2)), std::string::npos) << log;
  // --strict: the first bad item (the NaN IMU row, read at opening) ends the run, named.
  std::string strict_out;
  const int strict_rc = RunProgram(base + dir.Path("strict") + "' --strict", &strict_out);
  ASSERT_TRUE(WIFEXITED(strict_rc));
  EXPECT_EQ(WEXITSTATUS(strict_rc), 1) << strict_out;
  EXPECT_NE(strict_out.find("imu0/data.csv:102"), std::string::npos) << strict_out;
  EXPECT_EQ(YAML::LoadFile(dir.Path("strict/summary.yaml"))["exit_status"].as<std::string>(), "failed");
}

// Issues 17 and 14: offline runs are bit-for-bit repeatable: the same trajectory.txt,
// keyframes.txt and map.ply bytes run to run and pinned to one core (taskset -c 0, when
// present), in mode vo and in mode vio (static IMU: the vio code paths, the alignment
// refuses), and the same as with vo.mapping_thread false said explicitly (the default).
TEST(RunCommandTest, RunsAreBitForBitRepeatable) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  const std::string config = WriteRoomSequence(dir, 50, /*still=*/false);
  WriteStaticImu(dir, 50);
  const std::string offline_config = dir.Path("offline.yaml");
  {
    std::string text = ReadAll(config);
    const std::string vo = "vo: {";
    ASSERT_NE(text.find(vo), std::string::npos) << text;
    text.insert(text.find(vo) + vo.size(), "mapping_thread: false, ");
    std::ofstream f(offline_config);
    f << text;
  }
  const bool taskset = std::system("taskset -c 0 true > /dev/null 2>&1") == 0;
  for (const std::string mode : {"vo", "vio"}) {
    SCOPED_TRACE(mode);
    const std::string args = " run --dataset '" + dir.Path("seq/mav0") + "' --mode " + mode +
                             " --width 376 --height 240 --no-progress --config '";
    const std::vector<std::string> prefixes = {"", "", taskset ? "taskset -c 0 " : ""};
    std::vector<std::string> trajectories, keyframes, maps;
    for (size_t i = 0; i <= prefixes.size(); ++i) {
      const bool explicit_offline = i == prefixes.size();
      const std::string out_dir = dir.Path(mode + "_out" + std::to_string(i));
      std::string out;
      ASSERT_EQ(RunProgram((explicit_offline ? "" : prefixes[i]) + dvio + args +
                               (explicit_offline ? offline_config : config) + "' --out '" + out_dir + "'",
                           &out),
                0)
          << out;
      trajectories.push_back(ReadAll(out_dir + "/trajectory.txt"));
      keyframes.push_back(ReadAll(out_dir + "/keyframes.txt"));
      maps.push_back(ReadAll(out_dir + "/map.ply"));
    }
    ASSERT_GT(CountPoses(dir.Path(mode + "_out0/trajectory.txt")), 40);
    for (size_t i = 1; i < trajectories.size(); ++i) {
      const std::string what = i == prefixes.size() ? " (mapping_thread: false)"
                                                    : (prefixes[i].empty() ? "" : " under taskset");
      EXPECT_EQ(trajectories[i], trajectories[0]) << "run " << i << what;
      EXPECT_EQ(keyframes[i], keyframes[0]) << "run " << i << what;
      EXPECT_EQ(maps[i], maps[0]) << "run " << i << what;
    }
  }
  if (!taskset) std::printf("note: taskset not found; the third run was not pinned\n");
}

// Issue 14: `--realtime` (mapping thread, 20 Hz playback) runs to the end with every image
// accounted for (processed or dropped), and `--profile` prints the stage table that
// profile.md holds; timing.csv keeps its columns and adds the frontend's stages.
TEST(RunCommandTest, RealtimeRunWithProfile) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 50;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  std::string out;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(RunProgram(dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --width 376 --height 240 "
                       "--config '" + config + "' --no-progress --realtime --profile --out '" + dir.Path("rt") + "'",
                       &out),
            0)
      << out;
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Played back at 20 Hz: 49 intervals of 50 ms at least (the clock is held only while
  // initializing, which can only make it longer).
  EXPECT_GT(wall_s, 0.049 * (kFrames - 1) * 0.5) << "the playback clock did not pace the images";
  const YAML::Node s = YAML::LoadFile(dir.Path("rt/summary.yaml"));
  EXPECT_EQ(s["exit_status"].as<std::string>(), "ok");
  EXPECT_EQ(s["results"]["mapping_thread"].as<std::string>(), "true");
  const int processed = s["counts"]["frames"].as<int>(), dropped = s["counts"]["frames_dropped_realtime"].as<int>();
  EXPECT_EQ(processed + dropped, kFrames);
  if (processed >= 0.8 * kFrames) {  // else the machine is too loaded for real time: accuracy not the question
    EXPECT_GT(s["counts"]["frames_with_pose"].as<int>(), processed / 2);
  }
  EXPECT_EQ(CountPoses(dir.Path("rt/trajectory.txt")), s["counts"]["frames_with_pose"].as<int>());
  EXPECT_NE(out.find("frames_dropped_realtime: " + std::to_string(dropped)), std::string::npos) << out;
  const std::string profile = ReadAll(dir.Path("rt/profile.md"));
  EXPECT_NE(profile.find(std::to_string(processed) + " frames"), std::string::npos) << profile;
  EXPECT_NE(profile.find("| tracking |"), std::string::npos) << profile;
  EXPECT_NE(profile.find("mapping thread"), std::string::npos) << profile;
  EXPECT_NE(out.find("| window BA |"), std::string::npos) << out;  // --profile printed it
  std::ifstream timing(dir.Path("rt/timing.csv"));
  std::string header;
  std::getline(timing, header);
  EXPECT_EQ(header.rfind("t_ns,total_ms,preprocess_ms,frontend_ms,pyramid_ms,initializer_ms,tracking_ms,trace_ms,", 0),
            0u)
      << header;
  int rows = 0;
  for (std::string row; std::getline(timing, row);) rows += row.empty() ? 0 : 1;
  EXPECT_EQ(rows, processed);
}

// `dvio corrupt` (issue 17's fault injection) and what `dvio run` does with each fault: the
// fault is where faults.yaml says, and the run goes to the end (exit 0) with the fault
// logged where the policy drops items.
TEST(RunCommandTest, CorruptedSequencesRunToTheEnd) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  constexpr int kFrames = 40;
  const std::string config = WriteRoomSequence(dir, kFrames, /*still=*/false);
  const int64_t t0 = kT0;
  WriteStaticImu(dir, kFrames);
  std::string out;
  EXPECT_NE(RunProgram(dvio + " corrupt --dataset '" + dir.Path("seq") + "' --out '" + dir.Path("x") +
                           "' --fault no_such_fault",
                       &out),
            0);
  EXPECT_NE(out.find("unknown fault 'no_such_fault'"), std::string::npos) << out;
  struct Case {
    std::string fault, log;  // expected log.txt text ("" = none required)
  };
  const std::vector<Case> cases = {{"missing_images", "skipped (missing_image)"},
                                   {"truncated_images", "skipped (unreadable_image)"},
                                   {"nan_imu", "skipped (imu_row)"},
                                   {"duplicated_timestamps", "skipped (image_row)"},
                                   {"blackout", ""},
                                   {"imu_gap_1s", ""}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.fault);
    const std::string corrupted = dir.Path("c_" + c.fault), run_dir = dir.Path("r_" + c.fault);
    out.clear();
    ASSERT_EQ(RunProgram(dvio + " corrupt --dataset '" + dir.Path("seq") + "' --out '" + corrupted + "' --fault " +
                             c.fault + " --at 0.6",
                         &out),
              0)
        << out;
    const YAML::Node faults = YAML::LoadFile(corrupted + "/mav0/faults.yaml")["faults"];
    ASSERT_TRUE(faults && faults.size() >= 1u);
    const int64_t f0 = faults[0]["t0_ns"].as<int64_t>();
    EXPECT_GE(f0, t0 + 600'000'000LL);
    if (c.fault == "blackout") {
      // 1 s of black frames from 0.6 s: 20 images.
      const cv::Mat img = cv::imread(corrupted + "/mav0/cam0/data/" + std::to_string(f0) + ".png", cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(img.empty());
      EXPECT_EQ(cv::countNonZero(img), 0);
      EXPECT_EQ(faults[0]["what"].as<std::string>(), "20 images");
    }
    if (c.fault == "imu_gap_1s") {
      EXPECT_EQ(faults[0]["what"].as<std::string>(), "200 IMU rows");
    }
    out.clear();
    const int rc = RunProgram(dvio + " run --dataset '" + corrupted + "/mav0' --mode vo --width 376 --height 240 "
                              "--config '" + config + "' --no-progress --out '" + run_dir + "'",
                              &out);
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 0) << out;
    const YAML::Node s = YAML::LoadFile(run_dir + "/summary.yaml");
    EXPECT_EQ(s["exit_status"].as<std::string>(), "ok");
    if (!c.log.empty()) {
      EXPECT_NE(ReadAll(run_dir + "/log.txt").find(c.log), std::string::npos) << ReadAll(run_dir + "/log.txt");
    }
  }
}

// A run that gives no frame a pose (a camera that never moves: no initialization) is not
// "ok": exit code 3, exit_status no_pose, the reason kept.
TEST(RunCommandTest, NoPoseIsExitCode3) {
  const std::string dvio = DvioProgram();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  testing::TempDir dir;
  const std::string config = WriteRoomSequence(dir, 12, /*still=*/true);
  std::string out;
  const int rc = RunProgram(dvio + " run --dataset '" + dir.Path("seq/mav0") + "' --mode vo --out '" +
                                dir.Path("out") + "' --width 376 --height 240 --config '" + config + "' --no-progress",
                            &out);
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 3) << out;
  const YAML::Node s = YAML::LoadFile(dir.Path("out/summary.yaml"));
  EXPECT_EQ(s["exit_status"].as<std::string>(), "no_pose");
  EXPECT_NE(s["message"].as<std::string>().find("not initialized"), std::string::npos) << s["message"].as<std::string>();
  EXPECT_EQ(CountPoses(dir.Path("out/trajectory.txt")), 0);
}

}  // namespace
}  // namespace dvio
