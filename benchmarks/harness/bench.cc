// Benchmark runner and tables; see bench.h.
#include "dvio/benchmarks/harness/bench.h"

#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "dvio/benchmarks/harness/eval_report.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/text_parsing.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

std::string G(double v, const char* format = "%.4f") {
  if (v < 0) return "n/a";
  char b[40];
  std::snprintf(b, sizeof(b), format, v);
  return b;
}

size_t CountDataLines(const std::string& path) {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) {
    const std::string_view t = Trim(line);
    if (!t.empty() && t.front() != '#') ++n;
  }
  return n;
}

fs::path Mav0(const std::string& dataset) {
  fs::path p = dataset;
  if (fs::is_directory(p / "mav0")) p /= "mav0";
  return p;
}

// Mean of the total_ms column of a run's timing.csv; -1 if absent.
double MeanTotalMs(const std::string& timing_csv) {
  if (!fs::exists(timing_csv)) return -1;
  std::ifstream in(timing_csv);
  std::string header;
  if (!std::getline(in, header)) return -1;
  const auto names = SplitFields(header, Delimiter::kComma);
  size_t column = names.size();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == "total_ms" || names[i] == "ms" || names[i] == "frame_ms") column = i;
  }
  if (column == names.size()) return -1;
  double sum = 0;
  size_t n = 0;
  for (std::string line; std::getline(in, line);) {
    const auto f = SplitFields(line, Delimiter::kComma);
    double v = 0;
    if (column < f.size() && ParseDouble(f[column], &v) && std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : -1;
}

}  // namespace

std::string SequenceName(const std::string& dataset) {
  fs::path p = fs::path(dataset).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (p.filename() == "mav0") p = p.parent_path();
  return p.filename().string();
}

std::string FindByPrefix(const std::string& dir, const std::string& name) {
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return {};
  // Preferred: the longest stem that is a prefix of the name; else the shortest stem that
  // the name is a prefix of ("V1_01" -> "V1_01_easy", not "V1_01_easy_vicon2gt").
  std::string best;
  bool best_is_prefix = false;
  size_t best_len = 0;
  int best_rank = 99;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = entry.path().extension().string();
    const int rank = ext == ".txt" ? 0 : ext == ".tum" ? 1 : ext == ".csv" ? 2 : 99;
    if (rank == 99) continue;
    const std::string stem = entry.path().stem().string();
    const bool is_prefix = name.rfind(stem, 0) == 0;
    const bool extends = stem.rfind(name, 0) == 0;
    if (!is_prefix && !extends) continue;
    bool better = best.empty();
    if (!better && is_prefix != best_is_prefix) better = is_prefix;
    if (!better && is_prefix == best_is_prefix) {
      const bool longer = stem.size() > best_len, shorter = stem.size() < best_len;
      better = (is_prefix ? longer : shorter) || (stem.size() == best_len && rank < best_rank);
    }
    if (better) {
      best = entry.path().string();
      best_is_prefix = is_prefix;
      best_len = stem.size();
      best_rank = rank;
    }
  }
  return best;
}

std::string FindGroundTruth(const std::string& dataset, const std::string& gt_dir) {
  const fs::path mav0 = Mav0(dataset);
  for (const char* folder : {"state_groundtruth_estimate0", "gt0"}) {
    if (fs::exists(mav0 / folder / "data.csv")) return (mav0 / folder / "data.csv").string();
  }
  return FindByPrefix(gt_dir, SequenceName(dataset));
}

double SequenceDurationSeconds(const std::string& dataset) {
  const fs::path csv = Mav0(dataset) / "cam0" / "data.csv";
  if (!fs::exists(csv)) return 0.0;
  try {
    TableReader reader(csv.string(), Delimiter::kComma);
    int64_t first = -1, last = -1;
    while (reader.Next()) {
      int64_t t = 0;
      std::string why, warning;
      if (reader.fields().empty() || !ParseTimestampNs(reader.fields()[0], {}, &t, &why, &warning)) continue;
      if (first < 0) first = t;
      last = t;
    }
    return first >= 0 ? static_cast<double>(last - first) * 1e-9 : 0.0;
  } catch (const ParseError&) {
    return 0.0;
  }
}

SubprocessRunner::SubprocessRunner(std::string dvio_executable, std::vector<std::string> extra_args)
    : executable_(std::move(dvio_executable)), extra_args_(std::move(extra_args)) {}

SequenceRunReport SubprocessRunner::Run(const SequenceRunRequest& request) {
  SequenceRunReport report;
  report.trajectory_path = request.out_dir + "/trajectory.txt";
  std::vector<std::string> args = {executable_, "run", "--dataset", request.dataset, "--out", request.out_dir};
  if (!request.config_path.empty()) {
    args.push_back("--config");
    args.push_back(request.config_path);
  }
  args.insert(args.end(), extra_args_.begin(), extra_args_.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  fs::create_directories(request.out_dir);
  const std::string log = request.out_dir + "/run.log";
  const size_t total_frames = CountDataLines((Mav0(request.dataset) / "cam0" / "data.csv").string());
  const auto start = std::chrono::steady_clock::now();
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("bench: fork failed");
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    execv(argv[0], argv.data());
    std::_Exit(127);
  }
  int status = 0;
  while (true) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0) throw std::runtime_error("bench: waitpid failed");
    if (request.progress && total_frames > 0) {
      const size_t frames = CountDataLines(report.trajectory_path);
      request.progress(std::min(1.0, static_cast<double>(frames) / static_cast<double>(total_frames)),
                       std::to_string(frames) + "/" + std::to_string(total_frames) + " frames");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  report.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    report.exit_status = "failed";
    std::string last_line;
    std::ifstream in(log);
    for (std::string line; std::getline(in, line);) {
      if (!Trim(line).empty()) last_line = line;
    }
    report.message = "`dvio run` exited with status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                     (last_line.empty() ? "" : ": " + last_line) + " (see " + log + ")";
  }
  return report;
}

SequenceRunReport ExistingTrajectoryRunner::Run(const SequenceRunRequest& request) {
  SequenceRunReport report;
  report.trajectory_path = FindByPrefix(dir_, SequenceName(request.dataset));
  if (report.trajectory_path.empty()) {
    report.exit_status = "failed";
    report.message = "no trajectory for '" + SequenceName(request.dataset) + "' in " + dir_;
  }
  if (request.progress) request.progress(1.0, "existing trajectory");
  return report;
}

std::string BenchMarkdown(const std::vector<BenchRow>& rows, const std::string& title) {
  std::ostringstream md;
  md << "# " << title << "\n\n"
     << "| sequence | status | frames | ATE rmse [m] | RPE/frame rmse [m] | RPE segments [%] | scale error [%] | "
        "completion [%] | ms/frame | real-time factor | path [m] | ATE [% of path] |\n"
     << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const BenchRow& r : rows) {
    md << "| " << r.sequence << " | " << r.status << " | " << r.frames << " | " << G(r.ate_rmse_m) << " | "
       << G(r.rpe_frame_rmse_m) << " | " << G(r.rpe_segment_pct, "%.2f") << " | " << G(r.scale_error_pct, "%.2f")
       << " | " << G(r.completion < 0 ? -1 : 100 * r.completion, "%.1f") << " | " << G(r.ms_per_frame, "%.2f") << " | "
       << G(r.realtime_factor, "%.2f") << " | " << G(r.path_length_m, "%.2f") << " | "
       << G(r.ate_pct_of_path, "%.2f") << " |\n";
  }
  bool any_message = false;
  for (const BenchRow& r : rows) any_message |= !r.message.empty();
  if (any_message) {
    md << "\n";
    for (const BenchRow& r : rows) {
      if (!r.message.empty()) md << "- " << r.sequence << ": " << r.message << "\n";
    }
  }
  return md.str();
}

std::string BenchCsv(const std::vector<BenchRow>& rows) {
  std::ostringstream csv;
  csv << "sequence,status,frames,ate_rmse_m,rpe_frame_rmse_m,rpe_segment_pct,scale_error_pct,completion,ms_per_frame,"
         "realtime_factor,path_length_m,ate_pct_of_path\n";
  auto num = [](double v) { return v < 0 ? std::string() : G(v, "%.9g"); };
  for (const BenchRow& r : rows) {
    csv << r.sequence << ',' << r.status << ',' << r.frames << ',' << num(r.ate_rmse_m) << ',' << num(r.rpe_frame_rmse_m)
        << ',' << num(r.rpe_segment_pct) << ',' << num(r.scale_error_pct) << ',' << num(r.completion) << ','
        << num(r.ms_per_frame) << ',' << num(r.realtime_factor) << ',' << num(r.path_length_m) << ','
        << num(r.ate_pct_of_path) << '\n';
  }
  return csv.str();
}

std::vector<BenchRow> RunBench(const BenchOptions& options, SequenceRunner& runner, const std::string& version,
                               std::ostream& progress_stream) {
  std::vector<BenchRow> rows;
  fs::create_directories(options.out_dir);
  const auto bench_start = std::chrono::steady_clock::now();
  const size_t total = options.datasets.size();
  auto bar = [&](size_t index, const std::string& name, double fraction, const std::string& status) {
    if (!options.progress || (!options.progress_live && fraction < 1.0)) return;
    const double overall = (static_cast<double>(index) + fraction) / static_cast<double>(std::max<size_t>(total, 1));
    const int width = 30;
    const int filled = static_cast<int>(overall * width);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
    char line[256];
    std::snprintf(line, sizeof(line), "\r[%s%s] %3.0f%% seq %zu/%zu %s: %s, %.0f s   ", std::string(filled, '#').c_str(),
                  std::string(width - filled, '.').c_str(), 100 * overall, index + 1, total, name.c_str(),
                  status.c_str(), elapsed);
    progress_stream << (options.progress_live ? line : line + 1) << (options.progress_live ? "" : "\n") << std::flush;
  };
  for (size_t i = 0; i < total; ++i) {
    const std::string& dataset = options.datasets[i];
    BenchRow row;
    row.sequence = SequenceName(dataset);
    const std::string out = options.out_dir + "/" + row.sequence;
    bar(i, row.sequence, 0.0, "starting");
    SequenceRunRequest request{dataset, options.config_path, out,
                               [&](double f, const std::string& s) { bar(i, row.sequence, f, s); }};
    SequenceRunReport report;
    try {
      report = runner.Run(request);
    } catch (const std::exception& e) {
      report.exit_status = "failed";
      report.message = e.what();
    }
    if (report.exit_status != "ok") {
      row.status = "failed";
      row.message = report.message;
    }
    // Timing does not need a pose: ms/frame from timing.csv (mean total_ms) when the run
    // wrote one, else wall time over poses; real-time factor = sequence span / wall time.
    const double mean_ms = MeanTotalMs(out + "/timing.csv");
    if (mean_ms >= 0) row.ms_per_frame = mean_ms;
    const double duration = SequenceDurationSeconds(dataset);
    if (report.wall_s > 0 && duration > 0) row.realtime_factor = duration / report.wall_s;
    const std::string gt_path = FindGroundTruth(dataset, options.gt_dir);
    if (!report.trajectory_path.empty() && fs::exists(report.trajectory_path)) {
      try {
        Trajectory est;
        if (CountDataLines(report.trajectory_path) > 0) est = ReadTrajectory(report.trajectory_path);
        row.frames = est.states.size();
        if (row.ms_per_frame < 0 && report.wall_s > 0 && row.frames > 0) {
          row.ms_per_frame = 1000.0 * report.wall_s / static_cast<double>(row.frames);
        }
        if (gt_path.empty()) {
          if (row.status == "ok") row.status = "no ground truth";
        } else if (est.states.empty()) {
          // A run that never produced a pose (e.g. VO not initialized) covers nothing.
          if (row.status == "ok") row.status = "no poses";
          row.completion = 0.0;
        } else {
          const EvaluationResult r = EvaluateTrajectory(ReadTrajectory(gt_path), est, options.eval);
          row.ate_rmse_m = r.ate_m.rmse;
          row.rpe_frame_rmse_m = r.rpe_frame_m.rmse;
          double pct = 0;
          int n = 0;
          for (const RpeSegment& s : r.rpe_segments) {
            if (s.translation_pct.count > 0) {
              pct += s.translation_pct.mean;
              ++n;
            }
          }
          row.rpe_segment_pct = n > 0 ? pct / n : -1;
          row.scale_error_pct = r.scale_error_pct;
          row.completion = r.completion;
          row.path_length_m = r.gt_path_length_m;
          row.ate_pct_of_path = r.gt_path_length_m > 0 ? 100.0 * r.ate_m.rmse / r.gt_path_length_m : -1;
          fs::create_directories(out);
          WriteEvaluationJson(out + "/eval.json", r, options.eval, gt_path, report.trajectory_path);
          if (options.plots) {
            // A missing plotter (no matplotlib, script not found) costs the PNG, not the row.
            try {
              PlotEvaluation(out + "/trajectory.png", r, row.sequence);
            } catch (const std::exception& e) {
              row.message += (row.message.empty() ? "" : "; ") + std::string(e.what());
            }
          }
        }
      } catch (const std::exception& e) {
        if (row.status == "ok") row.status = "eval failed";
        row.message += (row.message.empty() ? "" : "; ") + std::string(e.what());
      }
    } else if (row.status == "ok") {
      row.status = "failed";
      row.message = "the run wrote no trajectory (" + report.trajectory_path + ")";
    }
    bar(i, row.sequence, 1.0, row.status);
    if (options.progress && options.progress_live) progress_stream << "\n";
    rows.push_back(row);
  }
  const std::string title = "dvio bench (" + runner.Name() + ", align " + AlignModeName(options.eval.align) + ")";
  std::ofstream(options.out_dir + "/bench.md") << BenchMarkdown(rows, title);
  std::ofstream(options.out_dir + "/bench.csv") << BenchCsv(rows);
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "version" << YAML::Value << version << YAML::Key << "runner" << YAML::Value
    << runner.Name() << YAML::Key << "config" << YAML::Value << options.config_path << YAML::Key << "gt_dir"
    << YAML::Value << options.gt_dir << YAML::Key << "align" << YAML::Value << AlignModeName(options.eval.align)
    << YAML::Key << "max_dt_s" << YAML::Value << options.eval.max_dt_ns * 1e-9 << YAML::Key << "datasets"
    << YAML::Value << options.datasets << YAML::Key << "wall_time_s" << YAML::Value
    << std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count() << YAML::EndMap;
  std::ofstream(options.out_dir + "/bench.yaml") << y.c_str() << "\n";
  return rows;
}

}  // namespace dvio
