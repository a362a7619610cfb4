// `dvio eval`: evaluates an estimated trajectory against ground truth the way evo and
// rpg_trajectory_evaluation do (benchmarks/harness/evaluation.h has the definitions).
// Both files may be TUM or EuRoC ASL csv (detected from content). Prints one statistic
// per line; the last line is `ate_rmse_m: <value>`.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "dvio/benchmarks/harness/eval_report.h"
#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/io/calibration.h"
#include "dvio/io/ground_truth.h"

namespace dvio::app {
namespace {

struct EvalArgs {
  std::string gt, est, align = "se3", plot, json, segments, sensor_frame;
  bool per_segment = false;
  double max_dt_s = 0.01;
  int align_first_n = -1;
  double completion_gap_s = 1.0;
  std::vector<double> rpe_lengths_m;
};

void RunEval(const EvalArgs& args) {
  EvaluationOptions options;
  options.align = ParseAlignMode(args.align);
  if (!(args.max_dt_s >= 0.0) || !std::isfinite(args.max_dt_s)) throw std::invalid_argument("--max-dt must be >= 0");
  options.max_dt_ns = static_cast<int64_t>(std::llround(args.max_dt_s * 1e9));
  options.align_num_poses = args.align_first_n;
  options.completion_max_gap_s = args.completion_gap_s;
  options.rpe_segment_lengths_m = args.rpe_lengths_m;
  Trajectory gt = ReadTrajectory(args.gt);
  Trajectory est = ReadTrajectory(args.est);
  if (!args.sensor_frame.empty()) {  // both moved from the body to the sensor (T_w_b T_b_s)
    const SE3 T_b_s = LoadEurocCameraYaml(args.sensor_frame).T_b_c;
    gt = ToSensorFrame(gt, T_b_s);
    est = ToSensorFrame(est, T_b_s);
    std::cout << "frame: sensor of " << args.sensor_frame << " (T_w_b T_b_s)\n";
  }
  std::string segments_path = args.segments;
  if (args.per_segment && segments_path.empty()) {
    segments_path = (std::filesystem::path(args.est).parent_path() / "segments.csv").string();
    if (!std::filesystem::exists(segments_path)) {
      throw std::invalid_argument("--per-segment: no segments.csv next to " + args.est + " (give --segments FILE)");
    }
  }
  std::optional<SegmentedEvaluation> segmented;
  if (!segments_path.empty()) segmented = EvaluatePerSegment(gt, est, ReadSegments(segments_path), options);
  const EvaluationResult result = segmented ? segmented->combined : EvaluateTrajectory(gt, est, options);
  int exit_code = 0;
  if (!args.json.empty()) {
    try {
      WriteEvaluationJson(args.json, result, options, args.gt, args.est);
    } catch (const std::exception& e) {
      std::cerr << "error: " << e.what() << "\n";
      exit_code = 1;
    }
  }
  if (!args.plot.empty()) {
    try {
      PlotEvaluation(args.plot, result, args.est);
    } catch (const std::exception& e) {
      std::cerr << "error: " << e.what() << "\n";
      exit_code = 1;
    }
  }
  // When --est lies in a run folder, say how that run ended (issue 19): a killed or
  // aborted run, or a trajectory its summary does not account for, is named first.
  const std::filesystem::path run_dir = std::filesystem::path(args.est).parent_path();
  if (std::filesystem::exists(run_dir / "summary.yaml")) {
    const RunStatus run = ReadRunStatus(run_dir.empty() ? "." : run_dir.string());
    if (run.has_summary) {
      std::cout << "run_status: " << run.exit_status << "\n";
      if (run.exit_status != "ok") std::cerr << "warning: the run in " << run_dir.string() << " is " << run.exit_status
                                             << (run.message.empty() ? "" : ": " + run.message) << "\n";
      for (const std::string& stale : run.stale) std::cerr << "warning: " << run_dir.string() << "/" << stale << "\n";
    }
  }
  std::cout << (segmented ? FormatSegmentedEvaluation(*segmented, options) : FormatEvaluation(result, options))
            << std::flush;
  if (exit_code != 0) throw ExitRequest{exit_code};
}

}  // namespace

void RegisterEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate a trajectory against ground truth (evo-compatible ATE; RPE, scale error, completion).\n"
      "GT and EST may be TUM (t[s] x y z qx qy qz qw) or EuRoC ASL csv (t[ns], p, q wxyz[, v, b_w, b_a]).\n"
      "The last output line is `ate_rmse_m: <value>`.");
  cmd->add_option("--gt", args->gt, "ground-truth trajectory file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--est", args->est, "estimated trajectory file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--align", args->align, "alignment before the ATE: se3 (evo -a), sim3 (evo -as), posyaw (4-DoF, rpg), none")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--max-dt", args->max_dt_s, "max timestamp difference for association [s] (evo's default)")
      ->capture_default_str();
  cmd->add_option("--align-first-n", args->align_first_n, "align on the first N associated poses only (-1: all)")
      ->capture_default_str();
  cmd->add_option("--rpe-lengths", args->rpe_lengths_m,
                  "RPE segment lengths [m] (default: 10,20,30,40,50 % of the ground-truth path)")
      ->delimiter(',');
  cmd->add_option("--completion-gap", args->completion_gap_s,
                  "estimate gaps longer than this [s] count as not covered in completion")
      ->capture_default_str();
  cmd->add_flag("--per-segment", args->per_segment,
               "align each trajectory segment (a run's segments.csv: re-initializations after a loss) on its own; "
               "the ATE is over all evaluated segments' poses, completion counts evaluated segments only");
  cmd->add_option("--segments", args->segments, "segments.csv to use with --per-segment (default: next to --est)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sensor-frame", args->sensor_frame,
                  "evaluate the pose of this sensor (a EuRoC sensor.yaml with T_BS, e.g. mav0/cam0/sensor.yaml): both "
                  "trajectories are moved from the body to it first; score monocular VO so (its body poses carry the "
                  "metric lever arm under an arbitrary scale, which a Sim(3) of body positions cannot fit)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--plot", args->plot, "write a PNG: top view, 3D, error over time, per axis");
  cmd->add_option("--json", args->json, "write all statistics as JSON");
  cmd->callback([args] { RunEval(*args); });
}

}  // namespace dvio::app
