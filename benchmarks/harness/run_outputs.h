// The run-outputs contract (issue 4) every command that runs a sequence follows:
//   DIR/trajectory.txt  TUM, T_w_b (body = IMU frame in the world frame), one line per
//                       frame, flushed as soon as it is written (a crash keeps what ran)
//   DIR/keyframes.txt   TUM, keyframe body poses (flushed per keyframe; a VO run replaces
//                       them at its end by the final poses, RewriteKeyframes)
//   DIR/map.ply         ASCII PLY point cloud, only when a map exists (WriteMap; optional
//                       per-point host keyframe and depth in the host camera)
//   DIR/timing.csv      per frame: t_ns, total_ms, then the named stage columns [ms]
//   DIR/summary.yaml    command, options used, version, git revision, dataset, counts,
//                       start time (UTC), wall time [s], exit status and message
// Usage: construct, call WriteFrame/WriteKeyframe/WriteTiming per frame, WriteMap once,
// SetCount as you go, Finish("ok") at the end. If the object is destroyed without
// Finish (an exception unwinding), summary.yaml is still written, with exit status
// "aborted", so every run directory says how it ended.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "dvio/graph/se3.h"

namespace dvio {

struct RunInfo {
  std::string command;       // e.g. "dvio run --dataset ... --out ..."
  std::string version;       // dvio::app::Version()
  std::string git_revision;  // dvio::app::GitRevision()
  std::string dataset;       // input sequence
  YAML::Node options;        // every option used (written verbatim under options:)
};

class RunOutputs {
 public:
  // Creates `out_dir` (and parents) and opens the per-frame files; throws
  // std::runtime_error naming the path if it cannot.
  RunOutputs(const std::string& out_dir, RunInfo info);
  ~RunOutputs();
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;

  const std::string& dir() const { return dir_; }
  std::string Path(const std::string& file) const { return dir_ + "/" + file; }

  void WriteFrame(int64_t t_ns, const SE3& T_w_b);
  void WriteKeyframe(int64_t t_ns, const SE3& T_w_b);
  // One timing row. The stage names of the first call become the header; later calls
  // must give the same names in the same order (std::invalid_argument otherwise).
  void WriteTiming(int64_t t_ns, double total_ms, const std::vector<std::pair<std::string, double>>& stages_ms = {});
  // Replaces keyframes.txt with these lines (same format), e.g. the final keyframe poses
  // of the window (after the last BA / at marginalization) at the end of a run.
  void RewriteKeyframes(const std::vector<std::pair<int64_t, SE3>>& keyframes);
  // map.ply with optional per-point grey value (0-255), host keyframe (property int
  // host_keyframe: index into the final keyframes.txt) and depth in the host camera (property
  // float depth, same unit as x y z); each given vector must match points_w in size.
  void WriteMap(const std::vector<Eigen::Vector3d>& points_w, const std::vector<uint8_t>& grey = {},
                const std::vector<int>& host_keyframe = {}, const std::vector<double>& depth = {});

  void SetCount(const std::string& name, int64_t value) { counts_[name] = value; }
  void AddCount(const std::string& name, int64_t delta = 1) { counts_[name] += delta; }
  // Extra key/value entries for summary.yaml (e.g. "ate_rmse_m").
  void SetResult(const std::string& name, const std::string& value) { results_[name] = value; }

  // Writes summary.yaml with `exit_status` ("ok", "failed", ...) and closes the files.
  // Idempotent: a second call rewrites the summary.
  void Finish(const std::string& exit_status, const std::string& message = "");
  double WallSeconds() const;

 private:
  void WriteSummary(const std::string& exit_status, const std::string& message);

  std::string dir_;
  RunInfo info_;
  std::ofstream trajectory_, keyframes_, timing_;
  std::vector<std::string> timing_stages_;
  bool timing_header_written_ = false;
  std::map<std::string, int64_t> counts_;
  std::map<std::string, std::string> results_;
  std::chrono::steady_clock::time_point start_;
  std::string start_utc_;
  bool finished_ = false;
};

}  // namespace dvio
