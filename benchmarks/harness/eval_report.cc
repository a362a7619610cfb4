// Text, JSON and plot output of an evaluation; see eval_report.h.
#include "dvio/benchmarks/harness/eval_report.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <sys/wait.h>
#include <vector>

#include "dvio/io/number_format.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

std::string G(double v) {
  char b[40];
  std::snprintf(b, sizeof(b), "%.9g", v);
  return b;
}

// with_rmse false: the caller prints the rmse itself (the ATE rmse is the last line).
void StatsLines(std::ostringstream& out, const std::string& prefix, const ErrorStats& s, const std::string& unit,
                bool with_rmse = true) {
  if (with_rmse) out << prefix << "_rmse_" << unit << ": " << G(s.rmse) << "\n";
  for (const auto& [name, value] : {std::pair<const char*, double>{"mean", s.mean}, {"median", s.median},
                                    {"std", s.std}, {"min", s.min}, {"max", s.max}}) {
    out << prefix << "_" << name << "_" << unit << ": " << G(value) << "\n";
  }
}

std::string JsonNumber(double v) { return std::isfinite(v) ? FormatDouble(v) : "null"; }

std::string JsonStats(const ErrorStats& s) {
  return "{\"count\": " + std::to_string(s.count) + ", \"rmse\": " + JsonNumber(s.rmse) + ", \"mean\": " +
         JsonNumber(s.mean) + ", \"median\": " + JsonNumber(s.median) + ", \"std\": " + JsonNumber(s.std) +
         ", \"min\": " + JsonNumber(s.min) + ", \"max\": " + JsonNumber(s.max) + "}";
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof(b), "\\u%04x", c);
      out += b;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

std::string FormatEvaluation(const EvaluationResult& r, const EvaluationOptions& options) {
  std::ostringstream out;
  out << "poses_gt: " << r.num_gt << "\nposes_est: " << r.num_est << "\npairs: " << r.num_pairs
      << "\nmax_dt_s: " << G(options.max_dt_ns * 1e-9) << "\nalign: " << AlignModeName(r.align)
      << (options.align_num_poses > 0 ? " (first " + std::to_string(options.align_num_poses) + " poses)" : "")
      << "\nalign_scale: " << G(r.alignment.scale) << "\n";
  StatsLines(out, "ate", r.ate_m, "m", /*with_rmse=*/false);
  StatsLines(out, "ate_rot", r.ate_rot_deg, "deg");
  out << "rpe_frame_rmse_m: " << G(r.rpe_frame_m.rmse) << "\nrpe_frame_rmse_deg: " << G(r.rpe_frame_deg.rmse) << "\n";
  for (const RpeSegment& seg : r.rpe_segments) {
    out << "rpe_" << G(seg.length_m) << "m: trans_mean_m " << G(seg.translation_m.mean) << " trans_mean_pct "
        << G(seg.translation_pct.mean) << " rot_mean_deg " << G(seg.rotation_deg.mean) << " (n "
        << seg.translation_m.count << ")\n";
  }
  out << "sim3_scale: " << G(r.sim3_scale) << "\nscale_error_pct: " << G(r.scale_error_pct) << "\ncompletion: "
      << G(r.completion) << "\ngt_path_length_m: " << G(r.gt_path_length_m) << "\n";
  out << "ate_rmse_m: " << G(r.ate_m.rmse) << "\n";
  return out.str();
}

std::string FormatSegmentedEvaluation(const SegmentedEvaluation& r, const EvaluationOptions& options) {
  std::ostringstream out;
  out << "segments: " << r.segments.size() << "\nsegments_evaluated: " << r.num_evaluated << "\n";
  for (const SegmentEvaluation& s : r.segments) {
    out << "segment_" << s.segment << ": poses " << s.num_est << " t_ns " << s.first_t_ns << " " << s.last_t_ns;
    if (s.evaluated) {
      out << " pairs " << s.result.num_pairs << " align_scale " << G(s.result.alignment.scale) << " ate_rmse_m "
          << G(s.result.ate_m.rmse) << " scale_error_pct " << G(s.result.scale_error_pct) << " gt_path_length_m "
          << G(s.result.gt_path_length_m) << "\n";
    } else {
      out << " not_evaluated (" << s.not_evaluated << ")\n";
    }
  }
  std::string combined = FormatEvaluation(r.combined, options);
  const std::string key = "\nalign: ";
  const size_t at = combined.find(key);
  if (at != std::string::npos) {
    const size_t end = combined.find('\n', at + key.size());
    combined.insert(end, " per segment");
  }
  out << combined;
  return out.str();
}

void WriteEvaluationJson(const std::string& path, const EvaluationResult& r, const EvaluationOptions& options,
                         const std::string& gt_path, const std::string& est_path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  const Eigen::Quaterniond& q = r.alignment.T_gt_est.rotation().quaternion();
  const Eigen::Vector3d& t = r.alignment.T_gt_est.translation();
  out << "{\n  \"ground_truth\": " << JsonString(gt_path) << ",\n  \"estimate\": " << JsonString(est_path)
      << ",\n  \"options\": {\"max_dt_s\": " << JsonNumber(options.max_dt_ns * 1e-9) << ", \"align\": \""
      << AlignModeName(options.align) << "\", \"align_num_poses\": " << options.align_num_poses
      << ", \"completion_max_gap_s\": " << JsonNumber(options.completion_max_gap_s) << "},\n"
      << "  \"poses_gt\": " << r.num_gt << ",\n  \"poses_est\": " << r.num_est << ",\n  \"pairs\": " << r.num_pairs
      << ",\n  \"alignment\": {\"scale\": " << JsonNumber(r.alignment.scale) << ", \"q_wxyz\": [" << JsonNumber(q.w())
      << ", " << JsonNumber(q.x()) << ", " << JsonNumber(q.y()) << ", " << JsonNumber(q.z()) << "], \"t\": ["
      << JsonNumber(t.x()) << ", " << JsonNumber(t.y()) << ", " << JsonNumber(t.z()) << "]},\n"
      << "  \"ate_m\": " << JsonStats(r.ate_m) << ",\n  \"ate_rot_deg\": " << JsonStats(r.ate_rot_deg)
      << ",\n  \"rpe_frame_m\": " << JsonStats(r.rpe_frame_m) << ",\n  \"rpe_frame_deg\": " << JsonStats(r.rpe_frame_deg)
      << ",\n  \"rpe_segments\": [";
  for (size_t i = 0; i < r.rpe_segments.size(); ++i) {
    const RpeSegment& s = r.rpe_segments[i];
    out << (i ? ",\n" : "\n") << "    {\"length_m\": " << JsonNumber(s.length_m)
        << ", \"translation_m\": " << JsonStats(s.translation_m) << ", \"translation_pct\": " << JsonStats(s.translation_pct)
        << ", \"rotation_deg\": " << JsonStats(s.rotation_deg) << "}";
  }
  out << "\n  ],\n  \"sim3_scale\": " << JsonNumber(r.sim3_scale) << ",\n  \"scale_error_pct\": "
      << JsonNumber(r.scale_error_pct) << ",\n  \"completion\": " << JsonNumber(r.completion)
      << ",\n  \"gt_path_length_m\": " << JsonNumber(r.gt_path_length_m) << ",\n  \"ate_rmse_m\": "
      << JsonNumber(r.ate_m.rmse) << "\n}\n";
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

void WriteAlignedPairsCsv(const std::string& path, const EvaluationResult& r) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "# t_s,gt_x,gt_y,gt_z,est_x,est_y,est_z,ate_m\n";
  for (size_t k = 0; k < r.t_s.size(); ++k) {
    out << FormatDouble(r.t_s[k]);
    for (int i = 0; i < 3; ++i) out << ',' << FormatDouble(r.p_gt[k][i]);
    for (int i = 0; i < 3; ++i) out << ',' << FormatDouble(r.p_est_aligned[k][i]);
    out << ',' << FormatDouble(r.ate_errors_m[k]) << '\n';
  }
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::string FindPlotScript() {
  if (const char* env = std::getenv("DVIO_PLOT_SCRIPT"); env != nullptr && *env != '\0') {
    return fs::exists(env) ? std::string(env) : std::string();
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    // Installed: <prefix>/bin/dvio and <prefix>/share/dvio/scripts/plot_trajectory.py.
    const fs::path installed = exe.parent_path().parent_path() / "share" / "dvio" / "scripts" / "plot_trajectory.py";
    if (fs::exists(installed)) return installed.string();
    for (fs::path dir = exe.parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path()) {
      const fs::path candidate = dir / "scripts" / "plot_trajectory.py";
      if (fs::exists(candidate)) return candidate.string();
    }
  }
  if (fs::exists("scripts/plot_trajectory.py")) return "scripts/plot_trajectory.py";
  return {};
}

void PlotEvaluation(const std::string& png_path, const EvaluationResult& result, const std::string& title) {
  const std::string script = FindPlotScript();
  if (script.empty()) {
    throw std::runtime_error("plot: scripts/plot_trajectory.py not found (set DVIO_PLOT_SCRIPT)");
  }
  const std::string pairs = png_path + ".pairs.csv";
  WriteAlignedPairsCsv(pairs, result);
  const char* python_env = std::getenv("DVIO_PYTHON");
  const std::string python = python_env != nullptr && *python_env != '\0' ? python_env : "/usr/bin/python3";
  // fork/exec (no shell): arguments are passed verbatim whatever characters paths hold.
  const std::string title_arg = title + " (" + AlignModeName(result.align) + ", ATE rmse " + G(result.ate_m.rmse) + " m)";
  std::vector<std::string> args = {python, script, pairs, png_path, title_arg};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("plot: fork failed");
  if (pid == 0) {
    execv(argv[0], argv.data());
    std::_Exit(127);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) throw std::runtime_error("plot: waitpid failed");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("plot: " + python + " " + script + " failed (exit status " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                             "); it needs numpy and matplotlib (scripts/install_deps.sh)");
  }
}

}  // namespace dvio
