// Benchmark runner and tables; see bench.h.
#include "dvio/benchmarks/harness/bench.h"

#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "dvio/benchmarks/harness/eval_report.h"
#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/io/calibration.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/text_parsing.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

// `dvio run`'s exit code 3 means the run finished but gave no frame a pose (app/run_guard.h):
// scored as "no poses" from its (empty) trajectory, not as a failure of the program.
bool RunExitIsFailure(int code) { return code != 0 && code != 3; }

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
  if (p.extension() == ".bag") return p.stem().string();  // "V1_01_easy.bag" -> "V1_01_easy"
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
  for (const char* folder : {"state_groundtruth_estimate0", "gt0", "mocap0"}) {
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

std::vector<std::string> RunArguments(const SequenceRunRequest& request, const std::vector<std::string>& extra_args) {
  std::vector<std::string> args = {"run", "--dataset", request.dataset, "--out", request.out_dir};
  if (!request.config_path.empty()) {
    args.push_back("--config");
    args.push_back(request.config_path);
  }
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  return args;
}

SubprocessRunner::SubprocessRunner(std::string dvio_executable, std::vector<std::string> extra_args)
    : executable_(std::move(dvio_executable)), extra_args_(std::move(extra_args)) {}

SequenceRunReport SubprocessRunner::Run(const SequenceRunRequest& request) {
  SequenceRunReport report;
  report.trajectory_path = request.out_dir + "/trajectory.txt";
  std::vector<std::string> args = {executable_};
  for (std::string& a : RunArguments(request, extra_args_)) args.push_back(std::move(a));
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
  if (!WIFEXITED(status) || RunExitIsFailure(WEXITSTATUS(status))) {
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

std::string RunModeFromSummary(const std::string& run_dir) {
  const fs::path summary = fs::path(run_dir) / "summary.yaml";
  std::error_code ec;
  if (!fs::exists(summary, ec)) return {};
  try {
    const YAML::Node root = YAML::LoadFile(summary.string());
    const YAML::Node mode = root["options"]["run"]["mode"];
    return mode && mode.IsScalar() ? mode.as<std::string>() : std::string();
  } catch (const YAML::Exception&) {
    return {};
  }
}

AlignMode AlignForMode(const std::string& mode, AlignMode fallback) {
  if (mode == "vio") return AlignMode::kSe3;
  if (mode == "vo") return AlignMode::kSim3;
  return fallback;
}

std::vector<BenchJob> PlanJobs(const BenchOptions& options) {
  if (options.repeats < 1) throw std::invalid_argument("bench: repeats must be >= 1");
  std::vector<std::string> configs = options.config_paths;
  if (configs.empty()) configs.push_back("");
  std::vector<std::string> names;
  for (const std::string& c : configs) {
    const std::string name = c.empty() ? "default" : fs::path(c).stem().string();
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      throw std::invalid_argument("bench: two configurations named '" + name + "' (file stems must differ)");
    }
    names.push_back(name);
  }
  std::vector<std::string> sequences;
  std::vector<BenchJob> jobs;
  for (const std::string& dataset : options.datasets) {
    const std::string sequence = SequenceName(dataset);
    if (std::find(sequences.begin(), sequences.end(), sequence) != sequences.end()) {
      throw std::invalid_argument("bench: two datasets named '" + sequence + "' (" + dataset + ")");
    }
    sequences.push_back(sequence);
    for (size_t c = 0; c < configs.size(); ++c) {
      for (int k = 1; k <= options.repeats; ++k) {
        BenchJob job;
        job.dataset = dataset;
        job.sequence = sequence;
        job.config_path = configs[c];
        job.config_name = names[c];
        job.repeat = k;
        fs::path out = fs::path(options.out_dir) / sequence;
        if (configs.size() > 1) out /= names[c];
        if (options.repeats > 1) out /= "run" + std::to_string(k);
        job.out_dir = out.string();
        jobs.push_back(job);
      }
    }
  }
  return jobs;
}

BenchRow EvaluateRun(const BenchOptions& options, const BenchJob& job, const SequenceRunReport& report) {
  BenchRow row;
  row.sequence = job.sequence;
  row.config = job.config_name;
  row.repeat = job.repeat;
  const std::string& out = job.out_dir;
  if (report.exit_status != "ok") {
    row.status = report.exit_status == "missing" ? "missing" : "failed";
    row.message = report.message;
  }
  // Timing does not need a pose: ms/frame from timing.csv (mean total_ms) when the run
  // wrote one, else wall time over poses; real-time factor = sequence span / wall time.
  const double mean_ms = MeanTotalMs(out + "/timing.csv");
  if (mean_ms >= 0) row.ms_per_frame = mean_ms;
  const double duration = SequenceDurationSeconds(job.dataset);
  if (report.wall_s > 0 && duration > 0) row.realtime_factor = duration / report.wall_s;
  row.mode = RunModeFromSummary(out);
  // The folder must be this run's (issue 19): a run whose process died without finishing,
  // or files the run's manifest does not account for, are not scored.
  if (row.status == "ok" && report.exit_status == "ok") {
    const RunStatus run = ReadRunStatus(out);
    if (run.has_summary && run.exit_status == "killed") {
      row.status = "failed";
      row.message = "killed: " + run.message;
      return row;
    }
    if (run.has_summary && !run.stale.empty()) {
      row.status = "failed";
      row.message = "stale outputs in " + out + ": " + run.stale.front();
      return row;
    }
  }
  EvaluationOptions eval = options.eval;
  if (options.auto_align) eval.align = AlignForMode(row.mode, options.auto_fallback);
  row.align = AlignModeName(eval.align);
  const std::string gt_path = FindGroundTruth(job.dataset, options.gt_dir);
  if (row.status == "missing") return row;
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
        const Trajectory gt = ReadTrajectory(gt_path);
        const EvaluationResult r = EvaluateTrajectory(gt, est, eval);
        row.ate_rmse_m = r.ate_m.rmse;
        row.ate_rot_deg = r.ate_rot_deg.rmse;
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
        // Camera-frame Sim(3) [% of path] of an estimate (cam_sim3_pct_of_path), T_b_c from the
        // dataset's cam0/sensor.yaml, read once; -1 without it.
        EvaluationOptions sim3_eval = eval;
        sim3_eval.align = AlignMode::kSim3;
        std::optional<SE3> T_b_c;
        Trajectory gt_cam;
        auto camera_sim3_pct = [&](const Trajectory& e) {
          if (!T_b_c) return -1.0;
          const EvaluationResult c = EvaluateTrajectory(gt_cam, ToSensorFrame(e, *T_b_c), sim3_eval);
          return c.gt_path_length_m > 0 ? 100.0 * c.ate_m.rmse / c.gt_path_length_m : -1.0;
        };
        const fs::path sensor_yaml = Mav0(job.dataset) / "cam0" / "sensor.yaml";
        if (fs::exists(sensor_yaml)) {
          try {
            T_b_c = LoadEurocCameraYaml(sensor_yaml.string()).T_b_c;
            gt_cam = ToSensorFrame(gt, *T_b_c);
            row.cam_sim3_pct_of_path = camera_sim3_pct(est);
          } catch (const std::exception& e) {
            T_b_c.reset();
            row.message += (row.message.empty() ? "" : "; ") + std::string("camera-frame Sim(3): ") + e.what();
          }
        }
        // The final trajectory beside the online one (a missing or unreadable file costs
        // these columns, not the row).
        const std::string final_path = (fs::path(report.trajectory_path).parent_path() / "trajectory_final.txt").string();
        if (fs::exists(final_path) && CountDataLines(final_path) > 0) {
          try {
            const Trajectory fin = ReadTrajectory(final_path);
            row.final_ate_rmse_m = EvaluateTrajectory(gt, fin, eval).ate_m.rmse;
            row.final_scale_error_pct = EvaluateTrajectory(gt, fin, sim3_eval).scale_error_pct;
            row.final_cam_sim3_pct_of_path = camera_sim3_pct(fin);
          } catch (const std::exception& e) {
            row.message += (row.message.empty() ? "" : "; ") + std::string("trajectory_final.txt: ") + e.what();
          }
        }
        fs::create_directories(out);
        WriteEvaluationJson(out + "/eval.json", r, eval, gt_path, report.trajectory_path);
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
  return row;
}

MetricSummary SummarizeValues(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !(v >= 0); }), values.end());
  MetricSummary s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) return s;
  const ErrorStats stats = ComputeStats(values);
  s.median = stats.median;
  s.min = stats.min;
  s.max = stats.max;
  s.mean = stats.mean;
  s.std = stats.std;
  return s;
}

std::vector<BenchSummary> SummarizeRuns(const std::vector<BenchRow>& rows) {
  std::vector<BenchSummary> out;
  std::vector<std::vector<const BenchRow*>> groups;
  for (const BenchRow& r : rows) {
    size_t g = 0;
    while (g < out.size() && !(out[g].sequence == r.sequence && out[g].config == r.config)) ++g;
    if (g == out.size()) {
      out.emplace_back();
      out.back().sequence = r.sequence;
      out.back().config = r.config;
      groups.emplace_back();
    }
    groups[g].push_back(&r);
  }
  for (size_t g = 0; g < out.size(); ++g) {
    BenchSummary& s = out[g];
    std::vector<double> ate, rot, rpe, seg, scale, completion, ms, rtf, path, pct, cam_pct, fin_ate, fin_scale, fin_cam;
    std::vector<std::string> aligns;
    for (const BenchRow* r : groups[g]) {
      ++s.runs;
      if (!r->align.empty() && std::find(aligns.begin(), aligns.end(), r->align) == aligns.end()) {
        aligns.push_back(r->align);
      }
      // Timing counts for every run that ran; accuracy only for evaluated runs. A run
      // that failed or produced no pose is not a run with a large error: it is counted
      // (runs_ok < runs) and named in failures, as DM-VIO's tables mark failed runs.
      ms.push_back(r->ms_per_frame);
      rtf.push_back(r->realtime_factor);
      if (r->status == "ok") {
        ++s.runs_ok;
        ate.push_back(r->ate_rmse_m);
        rot.push_back(r->ate_rot_deg);
        rpe.push_back(r->rpe_frame_rmse_m);
        seg.push_back(r->rpe_segment_pct);
        scale.push_back(r->scale_error_pct);
        completion.push_back(r->completion);
        path.push_back(r->path_length_m);
        pct.push_back(r->ate_pct_of_path);
        cam_pct.push_back(r->cam_sim3_pct_of_path);
        fin_ate.push_back(r->final_ate_rmse_m);
        fin_scale.push_back(r->final_scale_error_pct);
        fin_cam.push_back(r->final_cam_sim3_pct_of_path);
      } else {
        if (r->status == "no poses") completion.push_back(0.0);
        s.failures += (s.failures.empty() ? "" : "; ") + std::string("run") + std::to_string(r->repeat) + ": " +
                      r->status + (r->message.empty() ? "" : ": " + r->message);
      }
    }
    for (const std::string& a : aligns) s.align += (s.align.empty() ? "" : "+") + a;
    s.ate_m = SummarizeValues(ate);
    s.ate_rot_deg = SummarizeValues(rot);
    s.rpe_frame_m = SummarizeValues(rpe);
    s.rpe_segment_pct = SummarizeValues(seg);
    s.scale_error_pct = SummarizeValues(scale);
    s.completion = SummarizeValues(completion);
    s.ms_per_frame = SummarizeValues(ms);
    s.realtime_factor = SummarizeValues(rtf);
    s.path_length_m = SummarizeValues(path);
    s.ate_pct_of_path = SummarizeValues(pct);
    s.cam_sim3_pct_of_path = SummarizeValues(cam_pct);
    s.final_ate_m = SummarizeValues(fin_ate);
    s.final_scale_error_pct = SummarizeValues(fin_scale);
    s.final_cam_sim3_pct_of_path = SummarizeValues(fin_cam);
  }
  return out;
}

// ---- published results -------------------------------------------------------------------
namespace {

constexpr const char* kEurocSequences[] = {"MH_01_easy",      "MH_02_easy",   "MH_03_medium", "MH_04_difficult",
                                           "MH_05_difficult", "V1_01_easy",   "V1_02_medium", "V1_03_difficult",
                                           "V2_01_easy",      "V2_02_medium", "V2_03_difficult"};

}  // namespace

std::string EurocSequenceFor(const std::string& sequence) {
  for (const char* full : kEurocSequences) {
    const std::string name = full;
    const std::string short_name = name.substr(0, 5);                         // "V1_01"
    const std::string compact = name.substr(0, 2) + name.substr(3, 2);        // "V101"
    if (sequence.rfind(short_name, 0) == 0 || sequence.rfind(compact, 0) == 0) return name;
  }
  return {};
}

std::vector<PublishedResult> LoadPublishedResults(const std::string& path) {
  TableReader reader(path, Delimiter::kComma);
  std::vector<PublishedResult> out;
  bool header = true;
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (f.empty()) continue;
    if (header) {
      header = false;
      if (f[0] == "method") continue;
    }
    if (f.size() != 5) {
      reader.Fail("expected 5 fields method,sequence,ate_rmse_m,alignment,source, got " + std::to_string(f.size()));
    }
    PublishedResult r;
    r.method = std::string(Trim(f[0]));
    r.sequence = std::string(Trim(f[1]));
    r.alignment = std::string(Trim(f[3]));
    r.source = std::string(Trim(f[4]));
    const std::string_view ate = Trim(f[2]);
    if (!ate.empty() && ate != "x") {
      double v = 0;
      if (!ParseDouble(ate, &v) || !(v >= 0)) {
        reader.Fail("ate_rmse_m '" + std::string(ate) + "' is not a non-negative number (use x for failed)");
      }
      r.ate_rmse_m = v;
    }
    if (r.method.empty() || r.sequence.empty()) {
      reader.Fail("empty method or sequence");
    }
    out.push_back(r);
  }
  return out;
}

std::string FindPublishedResults() {
  const char* file = "euroc_published.csv";
  if (const char* env = std::getenv("DVIO_REFERENCE_DIR"); env != nullptr && *env != '\0') {
    const fs::path p = fs::path(env) / file;
    return fs::exists(p) ? p.string() : std::string();
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path installed = exe.parent_path().parent_path() / "share" / "dvio" / "reference" / file;
  if (fs::exists(installed)) return installed.string();
  for (fs::path dir = exe.parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path()) {
    const fs::path candidate = dir / "benchmarks" / "reference" / file;
    if (fs::exists(candidate)) return candidate.string();
  }
  return {};
}

// ---- tables ------------------------------------------------------------------------------
namespace {

std::string Median(const MetricSummary& m, const char* format = "%.4f", double scale = 1.0) {
  return m.count > 0 ? G(scale * m.median, format) : "n/a";
}
std::string Spread(const MetricSummary& m, const char* format = "%.4f") {
  if (m.count == 0) return "n/a";
  if (m.count == 1) return "(1 run)";
  return G(m.min, format) + "–" + G(m.max, format);
}

}  // namespace

std::string BenchMarkdown(const std::vector<BenchRow>& rows, const std::string& title,
                          const std::vector<PublishedResult>& published) {
  const std::vector<BenchSummary> summaries = SummarizeRuns(rows);
  int max_runs = 0;
  for (const BenchSummary& s : summaries) max_runs = std::max(max_runs, s.runs);
  std::ostringstream md;
  md << "# " << title << "\n\n"
     << "## Per sequence (median over " << max_runs << " run" << (max_runs == 1 ? "" : "s")
     << "; spread = min–max over the runs that finished)\n\n"
     << "| sequence | config | runs ok | align | ATE median [m] | ATE spread [m] | ATE rot median [deg] | "
        "RPE/frame [m] | RPE segments [%] | scale error [%] | completion [%] | ms/frame | real-time factor | "
        "path [m] | ATE [% of path] | camera Sim(3) [% of path] | final ATE [m] | final scale error [%] | "
        "final camera Sim(3) [% of path] |\n"
     << "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  // The average row: the mean over sequences of each median (DM-VIO's "avg" column).
  auto average = [&](auto member, double scale, const char* format) {
    double sum = 0;
    int n = 0;
    for (const BenchSummary& s : summaries) {
      const MetricSummary& m = s.*member;
      if (m.count > 0) {
        sum += scale * m.median;
        ++n;
      }
    }
    return n == 0 ? std::string("n/a") : G(sum / n, format) + (n < static_cast<int>(summaries.size()) ? "*" : "");
  };
  for (const BenchSummary& s : summaries) {
    md << "| " << s.sequence << " | " << s.config << " | " << s.runs_ok << "/" << s.runs << " | "
       << (s.align.empty() ? "-" : s.align) << " | " << Median(s.ate_m) << " | " << Spread(s.ate_m) << " | "
       << Median(s.ate_rot_deg, "%.3f") << " | " << Median(s.rpe_frame_m) << " | " << Median(s.rpe_segment_pct, "%.2f")
       << " | " << Median(s.scale_error_pct, "%.2f") << " | " << Median(s.completion, "%.1f", 100.0) << " | "
       << Median(s.ms_per_frame, "%.2f") << " | " << Median(s.realtime_factor, "%.2f") << " | "
       << Median(s.path_length_m, "%.2f") << " | " << Median(s.ate_pct_of_path, "%.2f") << " | "
       << Median(s.cam_sim3_pct_of_path, "%.4f") << " | " << Median(s.final_ate_m) << " | "
       << Median(s.final_scale_error_pct, "%.2f") << " | " << Median(s.final_cam_sim3_pct_of_path, "%.4f") << " |\n";
  }
  if (summaries.size() > 1) {
    int runs_ok = 0, runs = 0;
    for (const BenchSummary& s : summaries) {
      runs_ok += s.runs_ok;
      runs += s.runs;
    }
    md << "| **average** | | " << runs_ok << "/" << runs << " | | " << average(&BenchSummary::ate_m, 1, "%.4f")
       << " | | " << average(&BenchSummary::ate_rot_deg, 1, "%.3f") << " | "
       << average(&BenchSummary::rpe_frame_m, 1, "%.4f") << " | " << average(&BenchSummary::rpe_segment_pct, 1, "%.2f")
       << " | " << average(&BenchSummary::scale_error_pct, 1, "%.2f") << " | "
       << average(&BenchSummary::completion, 100, "%.1f") << " | " << average(&BenchSummary::ms_per_frame, 1, "%.2f")
       << " | " << average(&BenchSummary::realtime_factor, 1, "%.2f") << " | "
       << average(&BenchSummary::path_length_m, 1, "%.2f") << " | "
       << average(&BenchSummary::ate_pct_of_path, 1, "%.2f") << " | "
       << average(&BenchSummary::cam_sim3_pct_of_path, 1, "%.4f") << " | "
       << average(&BenchSummary::final_ate_m, 1, "%.4f") << " | "
       << average(&BenchSummary::final_scale_error_pct, 1, "%.2f") << " | "
       << average(&BenchSummary::final_cam_sim3_pct_of_path, 1, "%.4f") << " |\n";
    md << "\nAverage = mean over sequences of the medians; * = over the sequences with a value only.\n";
  }
  bool any_failure = false;
  for (const BenchSummary& s : summaries) any_failure |= !s.failures.empty();
  if (any_failure) {
    md << "\nRuns without a result:\n";
    for (const BenchSummary& s : summaries) {
      if (!s.failures.empty()) md << "- " << s.sequence << " (" << s.config << "): " << s.failures << "\n";
    }
  }

  // Published rows beside dvio's, for the sequences whose names are EuRoC sequences.
  if (!published.empty()) {
    std::vector<std::string> methods;
    for (const PublishedResult& p : published) {
      if (std::find(methods.begin(), methods.end(), p.method) == methods.end()) methods.push_back(p.method);
    }
    md << "\n## Published EuRoC results beside dvio's (ATE rmse [m])\n\n"
       << "Published numbers are for the real, full EuRoC sequences as their papers ran and aligned them "
          "(see the sources); they compare with dvio's only on the same real sequences and protocol.\n\n"
       << "| sequence | dvio median |";
    for (const std::string& m : methods) md << " " << m << " |";
    md << "\n|---|---:|";
    for (size_t i = 0; i < methods.size(); ++i) md << "---:|";
    md << "\n";
    std::vector<double> dvio_sum(1, 0.0);
    int matched = 0;
    for (const BenchSummary& s : summaries) {
      const std::string euroc = EurocSequenceFor(s.sequence);
      if (euroc.empty()) continue;
      ++matched;
      md << "| " << s.sequence << (euroc == s.sequence ? "" : " (" + euroc + ")") << " | " << Median(s.ate_m) << " |";
      for (const std::string& m : methods) {
        std::string cell = "-";
        for (const PublishedResult& p : published) {
          if (p.method == m && p.sequence == euroc) cell = p.ate_rmse_m < 0 ? "x" : G(p.ate_rmse_m, "%.3f");
        }
        md << " " << cell << " |";
      }
      md << "\n";
    }
    if (matched == 0) md << "| (no sequence name starts with an EuRoC name such as V1_01 or MH_02) | | \n";
    md << "\nSources (x = failed or not reported):\n";
    for (const std::string& m : methods) {
      for (const PublishedResult& p : published) {
        if (p.method == m) {
          md << "- " << m << " (" << p.alignment << "): " << p.source << "\n";
          break;
        }
      }
    }
  }

  md << "\n## Runs\n\n"
     << "| sequence | config | run | status | align | frames | ATE rmse [m] | ATE rot [deg] | RPE/frame rmse [m] | "
        "RPE segments [%] | scale error [%] | completion [%] | ms/frame | real-time factor | path [m] | "
        "ATE [% of path] | camera Sim(3) [% of path] | final ATE [m] | final scale error [%] | "
        "final camera Sim(3) [% of path] |\n"
     << "|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const BenchRow& r : rows) {
    md << "| " << r.sequence << " | " << r.config << " | " << r.repeat << " | " << r.status << " | "
       << (r.align.empty() ? "-" : r.align) << " | " << r.frames << " | " << G(r.ate_rmse_m) << " | "
       << G(r.ate_rot_deg, "%.3f") << " | " << G(r.rpe_frame_rmse_m) << " | " << G(r.rpe_segment_pct, "%.2f") << " | "
       << G(r.scale_error_pct, "%.2f") << " | " << G(r.completion < 0 ? -1 : 100 * r.completion, "%.1f") << " | "
       << G(r.ms_per_frame, "%.2f") << " | " << G(r.realtime_factor, "%.2f") << " | " << G(r.path_length_m, "%.2f")
       << " | " << G(r.ate_pct_of_path, "%.2f") << " | " << G(r.cam_sim3_pct_of_path, "%.4f") << " | "
       << G(r.final_ate_rmse_m) << " | " << G(r.final_scale_error_pct, "%.2f") << " | "
       << G(r.final_cam_sim3_pct_of_path, "%.4f") << " |\n";
  }
  bool any_message = false;
  for (const BenchRow& r : rows) any_message |= !r.message.empty();
  if (any_message) {
    md << "\n";
    for (const BenchRow& r : rows) {
      if (!r.message.empty()) md << "- " << r.sequence << " run " << r.repeat << ": " << r.message << "\n";
    }
  }
  return md.str();
}

std::string BenchCsv(const std::vector<BenchRow>& rows) {
  std::ostringstream csv;
  csv << "sequence,config,repeat,status,align,frames,ate_rmse_m,ate_rot_deg,rpe_frame_rmse_m,rpe_segment_pct,"
         "scale_error_pct,completion,ms_per_frame,realtime_factor,path_length_m,ate_pct_of_path\n";
  auto num = [](double v) { return v < 0 ? std::string() : G(v, "%.9g"); };
  for (const BenchRow& r : rows) {
    csv << r.sequence << ',' << r.config << ',' << r.repeat << ',' << r.status << ',' << r.align << ',' << r.frames
        << ',' << num(r.ate_rmse_m) << ',' << num(r.ate_rot_deg) << ',' << num(r.rpe_frame_rmse_m) << ','
        << num(r.rpe_segment_pct) << ',' << num(r.scale_error_pct) << ',' << num(r.completion) << ','
        << num(r.ms_per_frame) << ',' << num(r.realtime_factor) << ',' << num(r.path_length_m) << ','
        << num(r.ate_pct_of_path) << '\n';
  }
  return csv.str();
}

std::string BenchSummaryCsv(const std::vector<BenchSummary>& summaries) {
  std::ostringstream csv;
  csv << "sequence,config,runs,runs_ok,align,ate_median_m,ate_min_m,ate_max_m,ate_std_m,ate_rot_median_deg,"
         "rpe_frame_median_m,rpe_segment_median_pct,scale_error_median_pct,completion_median,ms_per_frame_median,"
         "realtime_factor_median,path_length_median_m,ate_pct_of_path_median\n";
  auto num = [](double v) { return v < 0 ? std::string() : G(v, "%.9g"); };
  auto med = [&](const MetricSummary& m) { return m.count > 0 ? num(m.median) : std::string(); };
  for (const BenchSummary& s : summaries) {
    csv << s.sequence << ',' << s.config << ',' << s.runs << ',' << s.runs_ok << ',' << s.align << ',' << med(s.ate_m)
        << ',' << (s.ate_m.count ? num(s.ate_m.min) : "") << ',' << (s.ate_m.count ? num(s.ate_m.max) : "") << ','
        << (s.ate_m.count ? num(s.ate_m.std) : "") << ',' << med(s.ate_rot_deg) << ',' << med(s.rpe_frame_m) << ','
        << med(s.rpe_segment_pct) << ',' << med(s.scale_error_pct) << ',' << med(s.completion) << ','
        << med(s.ms_per_frame) << ',' << med(s.realtime_factor) << ',' << med(s.path_length_m) << ','
        << med(s.ate_pct_of_path) << '\n';
  }
  return csv.str();
}

namespace {

std::string AlignDescription(const BenchOptions& options) {
  return options.auto_align ? std::string("auto (from the run's mode; vo: sim3, vio: se3; unknown: ") +
                                  AlignModeName(options.auto_fallback) + ")"
                            : std::string(AlignModeName(options.eval.align));
}

std::vector<PublishedResult> PublishedFor(const BenchOptions& options, std::vector<BenchRow>* rows_for_messages) {
  if (options.published_path.empty()) return {};
  try {
    return LoadPublishedResults(options.published_path);
  } catch (const std::exception& e) {
    if (rows_for_messages && !rows_for_messages->empty()) {
      rows_for_messages->front().message += std::string(rows_for_messages->front().message.empty() ? "" : "; ") +
                                            "published results not shown: " + e.what();
    }
    return {};
  }
}

void WriteTables(const BenchOptions& options, std::vector<BenchRow>& rows, const std::string& title,
                 const std::string& version, const std::string& runner_name, double wall_s) {
  const std::vector<PublishedResult> published = PublishedFor(options, &rows);
  std::ofstream(options.out_dir + "/bench.md") << BenchMarkdown(rows, title, published);
  std::ofstream(options.out_dir + "/bench.csv") << BenchCsv(rows);
  std::ofstream(options.out_dir + "/bench_summary.csv") << BenchSummaryCsv(SummarizeRuns(rows));
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "version" << YAML::Value << version << YAML::Key << "runner" << YAML::Value
    << runner_name << YAML::Key << "configs" << YAML::Value << options.config_paths << YAML::Key << "repeats"
    << YAML::Value << options.repeats << YAML::Key << "gt_dir" << YAML::Value << options.gt_dir << YAML::Key
    << "align" << YAML::Value << AlignDescription(options) << YAML::Key << "max_dt_s" << YAML::Value
    << options.eval.max_dt_ns * 1e-9 << YAML::Key << "published" << YAML::Value << options.published_path
    << YAML::Key << "datasets" << YAML::Value << options.datasets << YAML::Key << "wall_time_s" << YAML::Value
    << wall_s << YAML::EndMap;
  std::ofstream(options.out_dir + "/bench.yaml") << y.c_str() << "\n";
}

}  // namespace

std::vector<BenchRow> RunBench(const BenchOptions& options, SequenceRunner& runner, const std::string& version,
                               std::ostream& progress_stream) {
  const std::vector<BenchJob> jobs = PlanJobs(options);
  std::vector<BenchRow> rows;
  fs::create_directories(options.out_dir);
  const auto bench_start = std::chrono::steady_clock::now();
  const size_t total = jobs.size();
  auto bar = [&](size_t index, const std::string& name, double fraction, const std::string& status) {
    if (!options.progress || (!options.progress_live && fraction < 1.0)) return;
    const double overall = (static_cast<double>(index) + fraction) / static_cast<double>(std::max<size_t>(total, 1));
    const int width = 30;
    const int filled = static_cast<int>(overall * width);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
    char line[320];
    std::snprintf(line, sizeof(line), "\r[%s%s] %3.0f%% seq %zu/%zu %s: %s, %.0f s   ", std::string(filled, '#').c_str(),
                  std::string(width - filled, '.').c_str(), 100 * overall, index + 1, total, name.c_str(),
                  status.c_str(), elapsed);
    progress_stream << (options.progress_live ? line : line + 1) << (options.progress_live ? "" : "\n") << std::flush;
  };
  for (size_t i = 0; i < total; ++i) {
    const BenchJob& job = jobs[i];
    std::string label = job.sequence;
    if (job.config_name != "default") label += "/" + job.config_name;
    if (options.repeats > 1) label += " run " + std::to_string(job.repeat);
    bar(i, label, 0.0, "starting");
    SequenceRunRequest request{job.dataset, job.config_path, job.out_dir,
                               [&](double f, const std::string& s) { bar(i, label, f, s); }};
    SequenceRunReport report;
    try {
      report = runner.Run(request);
    } catch (const std::exception& e) {
      report.exit_status = "failed";
      report.message = e.what();
    }
    BenchRow row = EvaluateRun(options, job, report);
    bar(i, label, 1.0, row.status);
    if (options.progress && options.progress_live) progress_stream << "\n";
    rows.push_back(row);
  }
  const std::string title = "dvio bench (" + runner.Name() + ", align " + AlignDescription(options) + ")";
  WriteTables(options, rows, title, version, runner.Name(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count());
  return rows;
}

// ---- sweeps ------------------------------------------------------------------------------
namespace {

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

void WriteExecutable(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("bench: cannot write " + path.string());
  fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add);
}

std::string JobFileName(size_t index) {
  char b[32];
  std::snprintf(b, sizeof(b), "%04zu.sh", index);
  return b;
}

}  // namespace

std::vector<BenchJob> EmitJobs(const BenchOptions& options_in, const std::string& dvio_executable,
                               const std::vector<std::string>& run_args, const std::string& dir_in) {
  const fs::path dir = fs::absolute(dir_in).lexically_normal();
  BenchOptions options = options_in;
  options.out_dir = (dir / "runs").string();
  std::vector<std::string> datasets;
  for (const std::string& d : options.datasets) datasets.push_back(fs::absolute(d).lexically_normal().string());
  options.datasets = datasets;
  for (std::string& c : options.config_paths) c = fs::absolute(c).string();
  const std::vector<BenchJob> jobs = PlanJobs(options);
  if (jobs.empty()) throw std::invalid_argument("bench --emit-jobs: no jobs (no --dataset)");
  if (fs::exists(dir / "plan.yaml")) {
    throw std::runtime_error("bench --emit-jobs: " + (dir / "plan.yaml").string() +
                             " exists; remove the folder or choose another");
  }
  fs::create_directories(dir / "jobs");
  fs::create_directories(dir / "runs");
  fs::create_directories(dir / "slurm");
  std::ofstream tsv(dir / "jobs.tsv");
  tsv << "index\tsequence\tconfig\trepeat\trun_dir\tcommand\n";
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "dvio_bench_plan" << YAML::Value << 1;
  y << YAML::Key << "gt_dir" << YAML::Value << (options.gt_dir.empty() ? "" : fs::absolute(options.gt_dir).string());
  y << YAML::Key << "align" << YAML::Value << (options.auto_align ? "auto" : AlignModeName(options.eval.align));
  y << YAML::Key << "auto_fallback" << YAML::Value << AlignModeName(options.auto_fallback);
  y << YAML::Key << "max_dt_s" << YAML::Value << options.eval.max_dt_ns * 1e-9;
  y << YAML::Key << "plots" << YAML::Value << options.plots;
  y << YAML::Key << "published" << YAML::Value
    << (options.published_path.empty() ? "" : fs::absolute(options.published_path).string());
  y << YAML::Key << "repeats" << YAML::Value << options.repeats;
  y << YAML::Key << "configs" << YAML::Value << options.config_paths;
  y << YAML::Key << "datasets" << YAML::Value << options.datasets;
  y << YAML::Key << "jobs" << YAML::Value << YAML::BeginSeq;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const BenchJob& job = jobs[i];
    const SequenceRunRequest request{job.dataset, job.config_path, job.out_dir, {}};
    std::string command = ShellQuote(dvio_executable);
    for (const std::string& a : RunArguments(request, run_args)) command += " " + ShellQuote(a);
    std::ostringstream script;
    script << "#!/usr/bin/env bash\n"
           << "# dvio bench job " << i << " of " << jobs.size() << ": " << job.sequence << ", configuration "
           << job.config_name << ", run " << job.repeat << " (written by dvio bench --emit-jobs)\n"
           << "set -u\n"
           << "out=" << ShellQuote(job.out_dir) << "\n"
           << "mkdir -p \"$out\"\n"
           << "rm -f \"$out/job_status.yaml\"\n"
           << "start=$(date +%s.%N)\n"
           << command << " > \"$out/run.log\" 2>&1\n"
           << "code=$?\n"
           << "end=$(date +%s.%N)\n"
           << "printf 'exit_code: %d\\nwall_s: %s\\nhost: %s\\n' \"$code\" "
              "\"$(awk -v a=\"$start\" -v b=\"$end\" 'BEGIN { printf \"%.3f\", b - a }')\" \"$(hostname)\" "
              "> \"$out/job_status.yaml\"\n"
           << "exit \"$code\"\n";
    WriteExecutable(dir / "jobs" / JobFileName(i), script.str());
    tsv << i << '\t' << job.sequence << '\t' << job.config_name << '\t' << job.repeat << '\t' << job.out_dir << '\t'
        << command << '\n';
    y << YAML::BeginMap << YAML::Key << "index" << YAML::Value << i << YAML::Key << "dataset" << YAML::Value
      << job.dataset << YAML::Key << "sequence" << YAML::Value << job.sequence << YAML::Key << "config_path"
      << YAML::Value << job.config_path << YAML::Key << "config_name" << YAML::Value << job.config_name << YAML::Key
      << "repeat" << YAML::Value << job.repeat << YAML::Key << "run_dir" << YAML::Value << job.out_dir
      << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  std::ofstream(dir / "plan.yaml") << y.c_str() << "\n";
  const std::string n_minus_1 = std::to_string(jobs.size() - 1);
  WriteExecutable(dir / "run_parallel.sh",
                  "#!/usr/bin/env bash\n"
                  "# Runs every job of this sweep on one machine with GNU parallel (Debian package `parallel`),\n"
                  "# DVIO_JOBS at a time (default: the number of cores); then: dvio bench --collect " +
                      dir.string() +
                      "\n"
                      "set -euo pipefail\n"
                      "cd " + ShellQuote(dir.string()) + "\n"
                      "exec parallel --will-cite --jobs \"${DVIO_JOBS:-$(nproc)}\" --joblog parallel.joblog bash {} "
                      "::: jobs/*.sh\n");
  WriteExecutable(dir / "slurm_array.sbatch",
                  "#!/usr/bin/env bash\n"
                  "# Slurm job array over this sweep: sbatch " + (dir / "slurm_array.sbatch").string() +
                      "\n"
                      "# (one array task per job; then: dvio bench --collect " + dir.string() + ")\n"
                      "#SBATCH --job-name=dvio-bench\n"
                      "#SBATCH --array=0-" + n_minus_1 + "\n"
                      "#SBATCH --cpus-per-task=2\n"
                      "#SBATCH --output=" + (dir / "slurm").string() + "/%A_%a.out\n"
                      "set -euo pipefail\n"
                      "task=\"${SLURM_ARRAY_TASK_ID:?run through sbatch --array (or set SLURM_ARRAY_TASK_ID)}\"\n"
                      "exec bash " + ShellQuote((dir / "jobs").string()) + "/\"$(printf %04d \"$task\")\".sh\n");
  return jobs;
}

std::vector<BenchRow> CollectJobs(const std::string& dir_in, const std::string& version, std::vector<std::string>* missing,
                                  std::vector<std::string>* failed) {
  const fs::path dir = fs::absolute(dir_in);
  const fs::path plan_path = dir / "plan.yaml";
  if (!fs::exists(plan_path)) {
    throw std::runtime_error("bench --collect: " + plan_path.string() + " not found (written by --emit-jobs)");
  }
  YAML::Node plan;
  try {
    plan = YAML::LoadFile(plan_path.string());
  } catch (const YAML::Exception& e) {
    throw ParseError(plan_path.string(), e.mark.line + 1, e.msg);
  }
  BenchOptions options;
  std::vector<BenchJob> jobs;
  try {
    options.out_dir = dir.string();
    options.gt_dir = plan["gt_dir"].as<std::string>("");
    const std::string align = plan["align"].as<std::string>("auto");
    options.auto_align = align == "auto";
    if (!options.auto_align) options.eval.align = ParseAlignMode(align);
    options.auto_fallback = ParseAlignMode(plan["auto_fallback"].as<std::string>("se3"));
    options.eval.max_dt_ns = static_cast<int64_t>(std::llround(plan["max_dt_s"].as<double>(0.01) * 1e9));
    options.plots = plan["plots"].as<bool>(true);
    options.published_path = plan["published"].as<std::string>("");
    options.repeats = plan["repeats"].as<int>(1);
    options.config_paths = plan["configs"].as<std::vector<std::string>>(std::vector<std::string>{});
    options.datasets = plan["datasets"].as<std::vector<std::string>>(std::vector<std::string>{});
    for (const YAML::Node& j : plan["jobs"]) {
      BenchJob job;
      job.dataset = j["dataset"].as<std::string>();
      job.sequence = j["sequence"].as<std::string>();
      job.config_path = j["config_path"].as<std::string>("");
      job.config_name = j["config_name"].as<std::string>("default");
      job.repeat = j["repeat"].as<int>(1);
      job.out_dir = j["run_dir"].as<std::string>();
      jobs.push_back(job);
    }
  } catch (const YAML::Exception& e) {
    throw ParseError(plan_path.string(), e.mark.line + 1, e.msg);
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<BenchRow> rows;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const BenchJob& job = jobs[i];
    const std::string what = "job " + std::to_string(i) + " (" + job.sequence + ", " + job.config_name + ", run " +
                             std::to_string(job.repeat) + ")";
    SequenceRunReport report;
    report.trajectory_path = job.out_dir + "/trajectory.txt";
    const fs::path status_path = fs::path(job.out_dir) / "job_status.yaml";
    if (!fs::exists(status_path)) {
      report.exit_status = "missing";
      report.message = "not run (no " + status_path.string() + ")";
      if (missing) missing->push_back(what + ": " + report.message);
    } else {
      int code = -1;
      try {
        const YAML::Node status = YAML::LoadFile(status_path.string());
        code = status["exit_code"].as<int>(-1);
        report.wall_s = status["wall_s"].as<double>(0.0);
      } catch (const YAML::Exception& e) {
        report.message = status_path.string() + ": " + e.what();
      }
      if (RunExitIsFailure(code)) {
        report.exit_status = "failed";
        std::string last_line;
        std::ifstream in(job.out_dir + "/run.log");
        for (std::string line; std::getline(in, line);) {
          if (!Trim(line).empty()) last_line = line;
        }
        report.message = "`dvio run` exited with status " + std::to_string(code) +
                         (last_line.empty() ? "" : ": " + last_line) + " (see " + job.out_dir + "/run.log)";
        if (failed) failed->push_back(what + ": " + report.message);
      }
    }
    rows.push_back(EvaluateRun(options, job, report));
  }
  const std::string title = "dvio bench --collect " + dir.string() + " (align " + AlignDescription(options) + ")";
  WriteTables(options, rows, title, version, "collected jobs",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return rows;
}

}  // namespace dvio
