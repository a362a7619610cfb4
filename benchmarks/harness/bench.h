// The benchmark table: run each (sequence, configuration, repeat), evaluate it against
// its ground truth, and write markdown + CSV tables the way VIO papers report EuRoC: per
// sequence the median over repeated runs and their spread (DM-VIO and ORB-SLAM3 report
// the median of 10 runs), translation and rotation ATE, RPE, scale error, completion,
// ms per frame, real-time factor, an average row, and published rows of other systems
// beside dvio's (benchmarks/reference/euroc_published.csv, each number with its source).
//
// How a sequence is run is a SequenceRunner, so `dvio bench` is independent of the
// pipeline: SubprocessRunner calls `dvio run --dataset D --out O [--config C]` (the run
// command owns the pipeline and writes the run-outputs contract, run_outputs.h), and
// ExistingTrajectoryRunner evaluates trajectories computed elsewhere (e.g. published
// VINS-Mono results). A future in-process runner only has to implement Run().
//
// Sweeps: PlanJobs() lists the jobs (sequence x configuration x repeat); EmitJobs() writes
// one shell script per job plus a GNU parallel command line and a Slurm job-array script;
// CollectJobs() evaluates the finished jobs of such a folder into the same tables, listing
// the missing and failed ones. Direct runs and collected jobs go through the same
// EvaluateRun() and SummarizeRuns(), so both give the same table for the same runs.
//
// Output layout (run folders): OUT/<seq>/ with one configuration and one repeat (as
// before), OUT/<seq>/run<k>/ with repeats, OUT/<seq>/<config>/[run<k>/] with several
// configurations.
//
// Alignment: `align = auto` (the default) takes it from the run's mode, read from the
// run's summary.yaml (options.run.mode): SE(3) for "vio" (metric scale and gravity are
// observable), Sim(3) for "vo" (monocular: scale is not). A run without a known mode (an
// existing trajectory) uses auto_fallback (SE(3)). An explicit mode overrides it.
//
// Ground truth per sequence: mav0/state_groundtruth_estimate0, mav0/gt0 or mav0/mocap0
// (TUM-VI) data.csv if present, else the file in --gt-dir whose stem is the longest prefix
// of the sequence name ("V1_01_easy_head" -> "V1_01_easy.txt"; .txt preferred over .csv
// for equal stems).
#pragma once

#include <functional>
#include <memory>
#include <optional>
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

// The `dvio run` argument list for a request (without the executable).
std::vector<std::string> RunArguments(const SequenceRunRequest& request, const std::vector<std::string>& extra_args);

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

// The sequence name of a dataset path ("…/V1_01_easy_head/mav0" -> "V1_01_easy_head",
// "…/V1_01_easy.bag" -> "V1_01_easy"). A bag's ground truth comes from --gt-dir.
std::string SequenceName(const std::string& dataset);
// The file in `dir` (extensions .txt, .tum, .csv) best matching `name` by prefix; empty if
// none.
std::string FindByPrefix(const std::string& dir, const std::string& name);
// The ground truth of a sequence (see the header comment); empty if none.
std::string FindGroundTruth(const std::string& dataset, const std::string& gt_dir);
// First-to-last image time of cam0 [s], 0 if unknown.
double SequenceDurationSeconds(const std::string& dataset);
// The mode ("vo", "vio", ...) a run folder's summary.yaml records under options.run.mode;
// empty if there is none.
std::string RunModeFromSummary(const std::string& run_dir);
// The alignment for a run mode: "vio" -> SE(3), "vo" -> Sim(3), otherwise `fallback`.
AlignMode AlignForMode(const std::string& mode, AlignMode fallback);

struct BenchOptions {
  std::vector<std::string> datasets;
  // Configurations (YAML passed to the runner); empty: one run without --config. The
  // configuration's name in tables and folders is the file stem.
  std::vector<std::string> config_paths;
  int repeats = 1;          // runs per (sequence, configuration)
  std::string out_dir;      // tables here, one sub-folder per sequence
  std::string gt_dir;       // ground-truth folder for sequences without their own
  EvaluationOptions eval;   // max_dt, RPE segments; eval.align is ignored when auto_align
  bool auto_align = true;   // alignment from the run's mode (see the header comment)
  AlignMode auto_fallback = AlignMode::kSe3;  // auto, when the run's mode is unknown
  std::string published_path;  // published rows (CSV, see LoadPublishedResults); empty: none
  bool plots = true;        // PNG per run (scripts/plot_trajectory.py)
  bool progress = true;       // progress on `progress_stream`
  bool progress_live = true;  // redraw a bar in place (a terminal); false: one line per run
};

// One job: a sequence under one configuration, one repeat.
struct BenchJob {
  std::string dataset;
  std::string sequence;     // SequenceName(dataset)
  std::string config_path;  // may be empty
  std::string config_name;  // stem of config_path, "default" if none
  int repeat = 1;           // 1-based
  std::string out_dir;      // the run folder
};
// Every job of the options, sequence-major, then configuration, then repeat.
std::vector<BenchJob> PlanJobs(const BenchOptions& options);

// The evaluation of one run.
struct BenchRow {
  std::string sequence;
  std::string config = "default";
  int repeat = 1;
  std::string status = "ok";  // ok, failed, no ground truth, no poses, eval failed, missing
  std::string message;
  std::string align;          // alignment used ("sim3", "se3", ...)
  std::string mode;           // run mode from summary.yaml (empty: unknown)
  size_t frames = 0;          // trajectory poses
  double ate_rmse_m = -1, ate_rot_deg = -1, rpe_frame_rmse_m = -1, rpe_segment_pct = -1, scale_error_pct = -1,
         completion = -1;
  double ms_per_frame = -1, realtime_factor = -1;  // -1: unknown
  double path_length_m = -1;  // ground-truth path length over the associated poses
  double ate_pct_of_path = -1;  // 100 * ate_rmse_m / path_length_m
  // Sim(3) ATE of the CAMERA (estimate and truth moved by T_w_b T_b_c, T_b_c from the
  // dataset's mav0/cam0/sensor.yaml), % of the camera's ground-truth path, whatever `align`
  // is: the comparison with DSO-style monocular results (a VO's body pose carries the metric
  // lever arm under its arbitrary scale, which a body-frame Sim(3) cannot fit); -1 when the
  // dataset has no cam0/sensor.yaml or the row was not evaluated. In bench.md (last column of
  // both tables); bench.csv and bench_summary.csv keep their columns (readers take the last
  // one as ate_pct_of_path).
  double cam_sim3_pct_of_path = -1;
  // The run's final trajectory (trajectory_final.txt, vio/final_trajectory.h: every frame from
  // the final keyframe poses, DSO's and DM-VIO's result file), when the run wrote one: ATE
  // with the same alignment as ate_rmse_m, its scale error (Sim(3)) and its camera-frame
  // Sim(3) ATE [% of path]; -1 otherwise. In bench.md only (after the online columns).
  double final_ate_rmse_m = -1, final_scale_error_pct = -1, final_cam_sim3_pct_of_path = -1;
};

// Evaluates one finished run (writes eval.json and the plot into job.out_dir).
BenchRow EvaluateRun(const BenchOptions& options, const BenchJob& job, const SequenceRunReport& report);

// Per (sequence, configuration): medians over the runs whose status is ok, and the spread.
struct MetricSummary {
  int count = 0;  // runs with a value
  double median = -1, min = -1, max = -1, mean = -1, std = -1;
};
struct BenchSummary {
  std::string sequence;
  std::string config = "default";
  int runs = 0, runs_ok = 0;
  std::string align;  // alignment(s) used, e.g. "sim3"
  MetricSummary ate_m, ate_rot_deg, rpe_frame_m, rpe_segment_pct, scale_error_pct, completion, ms_per_frame,
      realtime_factor, path_length_m, ate_pct_of_path, cam_sim3_pct_of_path, final_ate_m, final_scale_error_pct,
      final_cam_sim3_pct_of_path;
  std::string failures;  // "run2: failed: ..." lines joined with "; "
};
// Summaries in the order the (sequence, configuration) pairs first appear in `rows`.
std::vector<BenchSummary> SummarizeRuns(const std::vector<BenchRow>& rows);
MetricSummary SummarizeValues(std::vector<double> values);  // ignores values < 0

// Published results (benchmarks/reference/euroc_published.csv): CSV with a header
//   method,sequence,ate_rmse_m,alignment,source
// one row per (method, sequence); '#' lines are comments; "x" or empty ate = failed/not
// reported. ParseError naming file:line on a malformed row.
struct PublishedResult {
  std::string method, sequence, alignment, source;
  double ate_rmse_m = -1;  // -1: failed / not reported
};
std::vector<PublishedResult> LoadPublishedResults(const std::string& path);
// Where the shipped table is: $DVIO_REFERENCE_DIR/euroc_published.csv, else
// <exe dir>/../share/dvio/reference/ (installed), else the first
// <ancestor of exe>/benchmarks/reference/ (build tree). Empty if none exists.
std::string FindPublishedResults();
// The EuRoC sequence (e.g. "V1_01_easy") whose short name ("V1_01", also "V101") starts
// `sequence`; empty if none.
std::string EurocSequenceFor(const std::string& sequence);

// Runs everything, writes the run folders, <out>/bench.md, <out>/bench.csv (one line
// per run), <out>/bench_summary.csv (one line per sequence and configuration) and
// <out>/bench.yaml (options, version info given in `version`); returns the per-run rows.
// Failures of one run are recorded in its row; the others still run.
std::vector<BenchRow> RunBench(const BenchOptions& options, SequenceRunner& runner, const std::string& version,
                               std::ostream& progress_stream);

// Sweeps. EmitJobs writes into `dir`:
//   plan.yaml             everything CollectJobs needs (options, datasets, jobs)
//   jobs.tsv              index, sequence, config, repeat, run folder, command line
//   jobs/<index>.sh       one job: `dvio run ...` into runs/..., then job_status.yaml
//                         (exit code, wall time) in its run folder
//   run_parallel.sh       GNU parallel over the job scripts (`parallel --jobs N`)
//   slurm_array.sbatch    `sbatch --array=0-(N-1)`: job <SLURM_ARRAY_TASK_ID>
// Returns the jobs (their out_dir under dir/runs).
std::vector<BenchJob> EmitJobs(const BenchOptions& options, const std::string& dvio_executable,
                               const std::vector<std::string>& run_args, const std::string& dir);
// Reads dir/plan.yaml, evaluates every finished job (status "missing" for jobs that never
// ran, "failed" for non-zero exit codes) and writes the tables into dir (as RunBench
// does). `missing` / `failed` receive the job descriptions (may be null).
std::vector<BenchRow> CollectJobs(const std::string& dir, const std::string& version, std::vector<std::string>* missing,
                                  std::vector<std::string>* failed);

// Table writers (also used by RunBench and CollectJobs).
std::string BenchMarkdown(const std::vector<BenchRow>& rows, const std::string& title,
                          const std::vector<PublishedResult>& published = {});
std::string BenchCsv(const std::vector<BenchRow>& rows);
std::string BenchSummaryCsv(const std::vector<BenchSummary>& summaries);

}  // namespace dvio
