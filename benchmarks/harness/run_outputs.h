// The run-outputs contract (issue 4) every command that runs a sequence follows:
//   DIR/trajectory.txt  TUM, T_w_b (body = IMU frame in the world frame), one line per
//                       frame, flushed as soon as it is written (a crash keeps what ran)
//   DIR/keyframes.txt   TUM, keyframe body poses (flushed per keyframe; a VO run replaces
//                       them at its end by the final poses, RewriteKeyframes)
//   DIR/trajectory_final.txt  TUM, T_w_b per frame from the final keyframe poses, written
//                       at the end of a run (WriteFinalTrajectory; dvio run, not every command)
//   DIR/map.ply         ASCII PLY point cloud, only when a map exists (WriteMap; optional
//                       per-point host keyframe and depth in the host camera)
//   DIR/timing.csv      per frame: t_ns, total_ms, then the named stage columns [ms]
//   DIR/summary.yaml    command, options used, version, git revision, dataset, counts,
//                       start time (UTC), wall time [s], exit status and message
// Usage: construct, call WriteFrame/WriteKeyframe/WriteTiming per frame, WriteMap once,
// SetCount as you go, Finish("ok") at the end. If the object is destroyed without
// Finish (an exception unwinding), summary.yaml is still written, with exit status
// "aborted", so every run directory says how it ended.
//
// A run owns its folder (issue 19). The constructor first removes what an earlier run
// left there (ClearRunFolder: every file of this contract, and every file the earlier
// summary.yaml listed under files:); files the user put there are left alone. summary.yaml
// carries the run's identity (run_id, pid, host) and a manifest, files: {name: bytes}, of
// every file the run wrote (RegisterFile for files written beside RunOutputs). Readers
// (dvio bench, dvio eval) check the folder with ReadRunStatus: a file missing from the
// manifest or with another size is stale, and a summary still "running" whose process is
// gone (same host) is reported as "killed".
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
  // Unique per run: <start UTC, compact>-<host>-<pid>-<4 hex digits>.
  const std::string& run_id() const { return run_id_; }
  // A file written into dir() by someone else for this run (frames.csv, log.txt, ...): it
  // is listed in the summary's manifest (and cleared by the next run).
  void RegisterFile(const std::string& file);
  std::string Path(const std::string& file) const { return dir_ + "/" + file; }

  void WriteFrame(int64_t t_ns, const SE3& T_w_b);
  void WriteKeyframe(int64_t t_ns, const SE3& T_w_b);
  // One timing row. The stage names of the first call become the header; later calls
  // must give the same names in the same order (std::invalid_argument otherwise).
  // stages_ms: (name, ms) per stage, the names static strings (e.g. literals).
  void WriteTiming(int64_t t_ns, double total_ms, const std::vector<std::pair<const char*, double>>& stages_ms = {});
  // Replaces keyframes.txt with these lines (same format), e.g. the final keyframe poses
  // of the window (after the last BA / at marginalization) at the end of a run.
  void RewriteKeyframes(const std::vector<std::pair<int64_t, SE3>>& keyframes);
  // Writes trajectory_final.txt (same format as trajectory.txt, registered in the manifest):
  // the final trajectory, every frame's pose from the final keyframe poses at the end of a run.
  void WriteFinalTrajectory(const std::vector<std::pair<int64_t, SE3>>& poses);
  // map.ply with optional per-point grey value (0-255), host keyframe (property int
  // host_keyframe: index into the final keyframes.txt) and depth in the host camera (property
  // float depth, same unit as x y z); each given vector must match points_w in size.
  void WriteMap(const std::vector<Eigen::Vector3d>& points_w, const std::vector<uint8_t>& grey = {},
                const std::vector<int>& host_keyframe = {}, const std::vector<double>& depth = {});

  void SetCount(const std::string& name, int64_t value) { counts_[name] = value; }
  void AddCount(const std::string& name, int64_t delta = 1) { counts_[name] += delta; }
  // One input item dropped instead of failing the run, by cause (summary.yaml's skipped:).
  void AddSkipped(const std::string& cause) { skipped_[cause] += 1; }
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
  std::map<std::string, int64_t> skipped_;
  std::map<std::string, std::string> results_;
  std::chrono::steady_clock::time_point start_;
  std::string start_utc_;
  std::string run_id_;
  std::vector<std::string> files_;  // manifest, in registration order
  bool finished_ = false;
};

// The files of the run-outputs contract (those RunOutputs and the run commands write).
const std::vector<std::string>& RunContractFiles();

// Removes from `dir` every contract file and every file listed in its summary.yaml's
// files: manifest (only plain names inside `dir`). Returns the names removed. A missing
// folder is not an error.
std::vector<std::string> ClearRunFolder(const std::string& dir);

struct RunStatus {
  bool has_summary = false;
  std::string exit_status;  // as written; "killed" if it says running and its process is gone
  std::string message;
  std::string run_id, host;
  int64_t pid = 0;
  // Manifest problems: "<file>: not written by this run" / "<file>: <n> bytes, summary says <m>".
  std::vector<std::string> stale;
  std::string error;        // the summary could not be read (text of the problem)
};

// Reads DIR/summary.yaml and checks the folder against it; never throws.
RunStatus ReadRunStatus(const std::string& dir);

// Rewrites DIR/summary.yaml's exit_status (and message, if not empty), keeping everything
// else, then re-measures the manifest. For what only the command knows after the run
// object is gone (an exception's text, a signal, no pose). Throws if there is no summary.
void UpdateRunSummary(const std::string& dir, const std::string& exit_status, const std::string& message,
                      const std::map<std::string, std::string>& extra_results = {});

}  // namespace dvio
