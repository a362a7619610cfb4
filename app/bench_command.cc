// `dvio bench --dataset DIR... [--config YAML] --out DIR`: runs each sequence, evaluates
// it against its ground truth and writes OUT/bench.md and OUT/bench.csv (ATE, RPE, scale
// error, completion, ms per frame, real-time factor), OUT/bench.yaml (options, version),
// and per sequence OUT/<seq>/ (run outputs, eval.json, trajectory.png).
//
// Runners (benchmarks/harness/bench.h): `--runner run` (default) executes
// `dvio run --dataset DIR --out OUT/<seq> [--config YAML] [--run-arg ...]` per sequence;
// `--runner existing --est-dir DIR` evaluates trajectories computed elsewhere (then a
// --dataset entry may also be a bare sequence name such as V1_01).
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "dvio/benchmarks/harness/bench.h"

namespace dvio::app {
namespace {

struct BenchArgs {
  std::vector<std::string> datasets;
  std::string config, out, gt_dir, runner = "run", est_dir, align = "se3";
  std::vector<std::string> run_args;
  double max_dt_s = 0.01;
  bool no_plots = false, no_progress = false;
};

void RunBenchCommand(const BenchArgs& a) {
  namespace fs = std::filesystem;
  BenchOptions options;
  options.datasets = a.datasets;
  options.config_path = a.config.empty() ? "" : fs::absolute(a.config).string();
  options.out_dir = a.out;
  options.gt_dir = a.gt_dir;
  options.eval.align = ParseAlignMode(a.align);
  if (!(a.max_dt_s >= 0)) throw std::invalid_argument("--max-dt must be >= 0");
  options.eval.max_dt_ns = static_cast<int64_t>(std::llround(a.max_dt_s * 1e9));
  options.plots = !a.no_plots;
  options.progress = !a.no_progress;
  options.progress_live = isatty(STDERR_FILENO) != 0;
  std::unique_ptr<SequenceRunner> runner;
  if (a.runner == "existing") {
    if (a.est_dir.empty()) throw std::invalid_argument("--runner existing needs --est-dir");
    runner = std::make_unique<ExistingTrajectoryRunner>(a.est_dir);
  } else {
    for (const std::string& d : a.datasets) {
      if (!fs::is_directory(d)) throw std::invalid_argument("--dataset " + d + ": no such folder");
    }
    std::error_code ec;
    const std::string self = fs::read_symlink("/proc/self/exe", ec).string();
    if (ec) throw std::runtime_error("bench: cannot locate the dvio executable (/proc/self/exe)");
    runner = std::make_unique<SubprocessRunner>(self, a.run_args);
  }
  const std::vector<BenchRow> rows =
      RunBench(options, *runner, std::string(Version()) + " (" + GitRevision() + ")", std::cerr);
  std::cout << BenchMarkdown(rows, "dvio bench (" + runner->Name() + ", align " + a.align + ")") << "tables: " << a.out
            << "/bench.md, " << a.out << "/bench.csv\n";
  int failed = 0;
  for (const BenchRow& r : rows) failed += r.status == "failed" || r.status == "eval failed";
  if (failed > 0) throw ExitRequest{1};
}

}  // namespace

void RegisterBenchCommand(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Run and evaluate EuRoC sequences; write a markdown + CSV table (ATE, RPE, scale, completion, timing)");
  cmd->add_option("--dataset", args->datasets, "EuRoC sequence folders (or names, with --runner existing)")
      ->required()
      ->expected(1, -1);
  cmd->add_option("--config", args->config, "YAML configuration passed to `dvio run`")->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "output folder (tables + one folder per sequence)")->required();
  cmd->add_option("--gt-dir", args->gt_dir,
                  "ground-truth folder for sequences without mav0/state_groundtruth_estimate0 or gt0 "
                  "(matched by longest name prefix, e.g. ../shared/data/euroc/groundtruth)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--runner", args->runner, "run: `dvio run` per sequence; existing: evaluate --est-dir trajectories")
      ->check(CLI::IsMember({"run", "existing"}))
      ->capture_default_str();
  cmd->add_option("--est-dir", args->est_dir, "trajectories for --runner existing")->check(CLI::ExistingDirectory);
  cmd->add_option("--run-arg", args->run_args, "extra argument for `dvio run` (repeatable)")->allow_extra_args(false);
  cmd->add_option("--align", args->align, "alignment for the ATE: se3, sim3, posyaw, none")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--max-dt", args->max_dt_s, "association max timestamp difference [s]")->capture_default_str();
  cmd->add_flag("--no-plots", args->no_plots, "skip the PNG per sequence");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar");
  cmd->callback([args] { RunBenchCommand(*args); });
}

}  // namespace dvio::app
