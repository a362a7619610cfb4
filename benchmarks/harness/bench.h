// The benchmark table: run each sequence, evaluate it against its ground truth, and
// write markdown + CSV tables (ATE, RPE, scale error, completion, ms per frame,
// real-time factor) with a progress bar on the terminal.
//
// How a sequence is run is a SequenceRunner, so `dvio bench` is independent of the
// pipeline: SubprocessRunner calls `dvio run --dataset D --out O [--config C]` (the run
// command owns the pipeline and writes the run-outputs contract, run_outputs.h), and
// ExistingTrajectoryRunner evaluates trajectories computed elsewhere (e.g. published
// VINS-Mono results). A future in-process runner only has to implement Run().
//
// Ground truth per sequence: mav0/state_groundtruth_estimate0 or mav0/gt0 if present,
// else the file in --gt-dir whose stem is the longest prefix of the sequence name
// ("V1_01_easy_head" -> "V1_01_easy.txt"; .txt preferred over .csv for equal stems).
#pragma once

#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "dvio/benchmarks/harness/evaluation.h"

namespace dvio {

struct SequenceRunRequest {
  std::string dataset;      // sequence folder (or a name, for ExistingTrajectoryRunner)
  std::string config_path;  // YAML passed on to the pipeline (may be empty)
  std::string out_dir;      // where the run writes its outputs
  // Called from time to time with the fraction done in [0, 1] and a short status.
  std::function<void(double, const std::string&)> progress;
};

struct SequenceRunReport {
  std::string exit_status = "ok";  // "ok" or "failed"
  std::string message;             // error text when failed
  std::string trajectory_path;     // TUM/ASL trajectory to evaluate
  double wall_s = 0.0;             // 0: unknown
};

class SequenceRunner {
 public:
  virtual ~SequenceRunner() = default;
  virtual std::string Name() const = 0;
  virtual SequenceRunReport Run(const SequenceRunRequest& request) = 0;
};

// Runs `<dvio> run --dataset D --out O [--config C] <extra_args...>` as a child process
// (stdout+stderr to O/run.log); progress from the lines of O/trajectory.txt (flushed
// per frame) against the number of images in cam0/data.csv.
class SubprocessRunner : public SequenceRunner {
 public:
  SubprocessRunner(std::string dvio_executable, std::vector<std::string> extra_args = {});
  std::string Name() const override { return "dvio run"; }
  SequenceRunReport Run(const SequenceRunRequest& request) override;

 private:
  std::string executable_;
  std::vector<std::string> extra_args_;
};

// Evaluates an existing trajectory: the file in `estimates_dir` whose stem is the
// longest prefix of the sequence name (or of which the sequence name is a prefix).
class ExistingTrajectoryRunner : public SequenceRunner {
 public:
  explicit ExistingTrajectoryRunner(std::string estimates_dir) : dir_(std::move(estimates_dir)) {}
  std::string Name() const override { return "existing trajectories in " + dir_; }
  SequenceRunReport Run(const SequenceRunRequest& request) override;

 private:
  std::string dir_;
};

// The sequence name of a dataset path ("…/V1_01_easy_head/mav0" -> "V1_01_easy_head").
std::string SequenceName(const std::string& dataset);
// The file in `dir` (extensions .txt, .tum, .csv) best matching `name` by prefix; empty if
// none.
std::string FindByPrefix(const std::string& dir, const std::string& name);
// The ground truth of a sequence (see the header comment); empty if none.
std::string FindGroundTruth(const std::string& dataset, const std::string& gt_dir);
// First-to-last image time of cam0 [s], 0 if unknown.
double SequenceDurationSeconds(const std::string& dataset);

struct BenchOptions {
  std::vector<std::string> datasets;
  std::string config_path;  // passed to the runner
  std::string out_dir;      // tables here, one sub-folder per sequence
  std::string gt_dir;       // ground-truth folder for sequences without their own
  EvaluationOptions eval;   // alignment etc. (default SE3, 10 ms)
  bool plots = true;        // PNG per sequence (scripts/plot_trajectory.py)
  bool progress = true;       // progress on `progress_stream`
  bool progress_live = true;  // redraw a bar in place (a terminal); false: one line per sequence
};

struct BenchRow {
  std::string sequence;
  std::string status = "ok";  // ok, failed, no ground truth, eval failed
  std::string message;
  size_t frames = 0;          // trajectory poses
  double ate_rmse_m = -1, rpe_frame_rmse_m = -1, rpe_segment_pct = -1, scale_error_pct = -1, completion = -1;
  double ms_per_frame = -1, realtime_factor = -1;  // -1: unknown
  double path_length_m = -1;  // ground-truth path length over the associated poses
  double ate_pct_of_path = -1;  // 100 * ate_rmse_m / path_length_m
};

// Runs everything, writes <out>/<sequence>/..., <out>/bench.md, <out>/bench.csv and
// <out>/bench.yaml (options, version info given in `version`), and returns the rows.
// Failures of one sequence are recorded in its row; the others still run.
std::vector<BenchRow> RunBench(const BenchOptions& options, SequenceRunner& runner, const std::string& version,
                               std::ostream& progress_stream);

// Table writers (also used by RunBench).
std::string BenchMarkdown(const std::vector<BenchRow>& rows, const std::string& title);
std::string BenchCsv(const std::vector<BenchRow>& rows);

}  // namespace dvio
