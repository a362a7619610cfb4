// `dvio bench --dataset DIR... [--config YAML]... [--repeats N] --out DIR`: runs each
// (sequence, configuration, repeat), evaluates it against its ground truth and writes
// OUT/bench.md (per sequence the median and spread over the runs, an average row, the
// published rows of other systems beside dvio's, and every run), OUT/bench.csv (one line
// per run), OUT/bench_summary.csv (one line per sequence), OUT/bench.yaml (options,
// version) and the run folders (run outputs, eval.json, trajectory.png). The alignment
// comes from each run's mode (vo: Sim(3), vio: SE(3)) unless --align says otherwise.
//
// Runners (benchmarks/harness/bench.h): `--runner run` (default) executes
// `dvio run --dataset DIR --out RUN_DIR [--config YAML] [--run-arg ...]` per job;
// `--runner existing --est-dir DIR` evaluates trajectories computed elsewhere (then a
// --dataset entry may also be a bare sequence name such as V1_01).
//
// Sweeps: `--emit-jobs DIR` writes the jobs instead of running them (a script each, a GNU
// parallel command line, a Slurm job-array script); `--collect DIR` builds the same tables
// from the finished jobs and lists the missing and failed ones (exit status 1 if any).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "dvio/benchmarks/harness/bench.h"

namespace dvio::app {
namespace {

struct BenchArgs {
  std::vector<std::string> datasets;
  std::vector<std::string> configs;
  std::string out, gt_dir, runner = "run", est_dir, align = "auto", auto_fallback = "se3";
  std::vector<std::string> run_args;
  std::string mode;  // --mode: passed to `dvio run` (vio -> SE(3) + scale error, vo -> Sim(3))
  double max_dt_s = 0.01;
  int repeats = 1;
  std::string published;
  std::string emit_jobs, collect;
  bool no_published = false, no_plots = false, no_progress = false;
};

std::string SelfExecutable() {
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec) throw std::runtime_error("bench: cannot locate the dvio executable (/proc/self/exe)");
  return self;
}

void RunBenchCommand(const BenchArgs& a) {
  namespace fs = std::filesystem;
  const std::string version = std::string(Version()) + " (" + GitRevision() + ")";
  if (!a.collect.empty()) {
    std::vector<std::string> missing, failed;
    const std::vector<BenchRow> rows = CollectJobs(a.collect, version, &missing, &failed);
    std::ifstream md(a.collect + "/bench.md");
    std::cout << md.rdbuf();
    for (const std::string& m : missing) std::cout << "missing: " << m << "\n";
    for (const std::string& f : failed) std::cout << "failed: " << f << "\n";
    std::cout << "collected: " << rows.size() - missing.size() - failed.size() << " finished, " << missing.size()
              << " missing, " << failed.size() << " failed of " << rows.size() << " jobs\n"
              << "tables: " << a.collect << "/bench.md, " << a.collect << "/bench.csv\n";
    if (!missing.empty() || !failed.empty()) throw ExitRequest{1};
    return;
  }
  if (a.datasets.empty()) throw std::invalid_argument("bench: --dataset is required (unless --collect)");
  BenchOptions options;
  options.datasets = a.datasets;
  for (const std::string& c : a.configs) options.config_paths.push_back(fs::absolute(c).string());
  options.repeats = a.repeats;
  options.out_dir = a.out;
  options.gt_dir = a.gt_dir;
  options.auto_align = a.align == "auto";
  if (!options.auto_align) options.eval.align = ParseAlignMode(a.align);
  options.auto_fallback = ParseAlignMode(a.auto_fallback);
  if (!(a.max_dt_s >= 0)) throw std::invalid_argument("--max-dt must be >= 0");
  options.eval.max_dt_ns = static_cast<int64_t>(std::llround(a.max_dt_s * 1e9));
  if (!a.no_published) options.published_path = a.published.empty() ? FindPublishedResults() : a.published;
  options.plots = !a.no_plots;
  options.progress = !a.no_progress;
  options.progress_live = isatty(STDERR_FILENO) != 0;
  if (!a.emit_jobs.empty()) {
    if (a.runner != "run") throw std::invalid_argument("--emit-jobs needs --runner run");
    for (const std::string& d : a.datasets) {
      if (!fs::is_directory(d) && !(fs::is_regular_file(d) && fs::path(d).extension() == ".bag")) {
        throw std::invalid_argument("--dataset " + d + ": no such folder (or .bag file)");
      }
    }
    const std::vector<BenchJob> jobs = EmitJobs(options, SelfExecutable(), a.run_args, a.emit_jobs);
    const std::string dir = fs::absolute(a.emit_jobs).lexically_normal().string();
    std::cout << "jobs: " << jobs.size() << " (" << dir << "/jobs.tsv)\n"
              << "one machine (GNU parallel): bash " << dir << "/run_parallel.sh\n"
              << "  i.e. cd " << dir << " && parallel --will-cite --jobs $(nproc) --joblog parallel.joblog bash {} ::: jobs/*.sh\n"
              << "cluster (Slurm): sbatch " << dir << "/slurm_array.sbatch   (--array=0-" << jobs.size() - 1 << ")\n"
              << "then: dvio bench --collect " << dir << "\n";
    return;
  }
  if (a.out.empty()) throw std::invalid_argument("bench: --out is required");
  std::unique_ptr<SequenceRunner> runner;
  if (a.runner == "existing") {
    if (a.est_dir.empty()) throw std::invalid_argument("--runner existing needs --est-dir");
    runner = std::make_unique<ExistingTrajectoryRunner>(a.est_dir);
  } else {
    for (const std::string& d : a.datasets) {
      if (!fs::is_directory(d) && !(fs::is_regular_file(d) && fs::path(d).extension() == ".bag")) {
        throw std::invalid_argument("--dataset " + d + ": no such folder (or .bag file)");
      }
    }
    runner = std::make_unique<SubprocessRunner>(SelfExecutable(), a.run_args);
  }
  const std::vector<BenchRow> rows = RunBench(options, *runner, version, std::cerr);
  std::ifstream md(a.out + "/bench.md");
  std::cout << md.rdbuf() << "tables: " << a.out << "/bench.md, " << a.out << "/bench.csv, " << a.out
            << "/bench_summary.csv\n";
  int failed = 0;
  for (const BenchRow& r : rows) failed += r.status == "failed" || r.status == "eval failed";
  if (failed > 0) throw ExitRequest{1};
}

}  // namespace

void RegisterBenchCommand(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Run and evaluate EuRoC sequences (repeats, configurations); write markdown + CSV tables with the median "
      "and spread per sequence, an average row and published results; or emit/collect a sweep of jobs");
  cmd->add_option("--dataset", args->datasets, "EuRoC sequence folders (or names, with --runner existing)")
      ->expected(1, -1);
  cmd->add_option("--config", args->configs,
                  "YAML configuration passed to `dvio run`; repeat the flag for several configurations (a sweep)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--repeats", args->repeats, "runs per sequence and configuration (median and spread over them)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--out", args->out, "output folder (tables + one folder per sequence)");
  cmd->add_option("--gt-dir", args->gt_dir,
                  "ground-truth folder for sequences without mav0/state_groundtruth_estimate0, gt0 or mocap0 "
                  "(matched by longest name prefix, e.g. ../shared/data/euroc/groundtruth)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--runner", args->runner, "run: `dvio run` per sequence; existing: evaluate --est-dir trajectories")
      ->check(CLI::IsMember({"run", "existing"}))
      ->capture_default_str();
  cmd->add_option("--est-dir", args->est_dir, "trajectories for --runner existing")->check(CLI::ExistingDirectory);
  cmd->add_option("--run-arg", args->run_args, "extra argument for `dvio run` (repeatable)")->allow_extra_args(false);
  cmd->add_option("--align", args->align,
                  "alignment for the ATE: auto (from each run's mode: vo -> sim3, vio -> se3), se3, sim3, posyaw, "
                  "none")
      ->check(CLI::IsMember({"auto", "se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--auto-fallback", args->auto_fallback, "alignment for --align auto when a run's mode is unknown")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--max-dt", args->max_dt_s, "association max timestamp difference [s]")->capture_default_str();
  cmd->add_option("--published", args->published,
                  "published results CSV (default: euroc_published.csv found beside the program, see "
                  "benchmarks/reference/README.md)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--no-published", args->no_published, "no published rows in bench.md");
  cmd->add_option("--emit-jobs", args->emit_jobs,
                  "write one job script per (sequence, configuration, repeat), a GNU parallel command line and a "
                  "Slurm job-array script into this folder instead of running");
  cmd->add_option("--collect", args->collect, "build the tables from the finished jobs of an --emit-jobs folder");
  cmd->add_flag("--no-plots", args->no_plots, "skip the PNG per run");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar");
  cmd->add_option("--mode", args->mode,
                  "run mode passed to `dvio run` (vio: camera + IMU, evaluated in SE(3) with the scale error; "
                  "vo: Sim(3)); default: dvio run's (vio when the dataset has imu0)")
      ->check(CLI::IsMember({"vo", "vio"}));
  cmd->callback([args] {
    BenchArgs a = *args;
    if (!a.mode.empty()) a.run_args.insert(a.run_args.begin(), {"--mode", a.mode});
    RunBenchCommand(a);
  });
}

}  // namespace dvio::app
