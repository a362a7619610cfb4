// Run-outputs writer; the contract is in run_outputs.h.
#include "dvio/benchmarks/harness/run_outputs.h"

#include <ctime>
#include <filesystem>
#include <stdexcept>

#include "dvio/io/ground_truth.h"
#include "dvio/io/number_format.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

std::ofstream Open(const std::string& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  return out;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace

RunOutputs::RunOutputs(const std::string& out_dir, RunInfo info)
    : dir_(out_dir), info_(std::move(info)), start_(std::chrono::steady_clock::now()), start_utc_(UtcNow()) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) throw std::runtime_error(dir_ + ": cannot create output folder: " + ec.message());
  trajectory_ = Open(Path("trajectory.txt"));
  keyframes_ = Open(Path("keyframes.txt"));
  timing_ = Open(Path("timing.csv"));
  trajectory_ << "# timestamp[s] tx ty tz qx qy qz qw (T_w_b, body = IMU)\n" << std::flush;
  keyframes_ << "# timestamp[s] tx ty tz qx qy qz qw (keyframe T_w_b)\n" << std::flush;
  // A summary exists from the start, so a killed run is recognisable.
  WriteSummary("running", "");
}

RunOutputs::~RunOutputs() {
  if (finished_) return;
  try {
    Finish("aborted", "the run ended without Finish() (exception or early return)");
  } catch (...) {
    // A destructor must not throw; the summary stays "running".
  }
}

void RunOutputs::WriteFrame(int64_t t_ns, const SE3& T_w_b) {
  trajectory_ << FormatTumLine(t_ns, T_w_b) << '\n' << std::flush;
  if (!trajectory_) throw std::runtime_error(Path("trajectory.txt") + ": write failed");
}

void RunOutputs::WriteKeyframe(int64_t t_ns, const SE3& T_w_b) {
  keyframes_ << FormatTumLine(t_ns, T_w_b) << '\n' << std::flush;
  if (!keyframes_) throw std::runtime_error(Path("keyframes.txt") + ": write failed");
}

void RunOutputs::WriteTiming(int64_t t_ns, double total_ms, const std::vector<std::pair<std::string, double>>& stages_ms) {
  if (!timing_header_written_) {
    timing_ << "t_ns,total_ms";
    for (const auto& [name, ms] : stages_ms) {
      timing_ << ',' << name << "_ms";
      timing_stages_.push_back(name);
    }
    timing_ << '\n';
    timing_header_written_ = true;
  } else {
    bool same = stages_ms.size() == timing_stages_.size();
    for (size_t i = 0; same && i < stages_ms.size(); ++i) same = stages_ms[i].first == timing_stages_[i];
    if (!same) throw std::invalid_argument("WriteTiming: stage names differ from the first row's");
  }
  timing_ << t_ns << ',' << FormatDouble(total_ms);
  for (const auto& [name, ms] : stages_ms) timing_ << ',' << FormatDouble(ms);
  timing_ << '\n' << std::flush;
}

void RunOutputs::RewriteKeyframes(const std::vector<std::pair<int64_t, SE3>>& keyframes) {
  keyframes_.close();
  keyframes_ = Open(Path("keyframes.txt"));
  keyframes_ << "# timestamp[s] tx ty tz qx qy qz qw (keyframe T_w_b, final)\n";
  for (const auto& [t_ns, T_w_b] : keyframes) keyframes_ << FormatTumLine(t_ns, T_w_b) << '\n';
  keyframes_.flush();
  if (!keyframes_) throw std::runtime_error(Path("keyframes.txt") + ": write failed");
}

void RunOutputs::WriteMap(const std::vector<Eigen::Vector3d>& points_w, const std::vector<uint8_t>& grey,
                          const std::vector<int>& host_keyframe, const std::vector<double>& depth) {
  if (!grey.empty() && grey.size() != points_w.size()) throw std::invalid_argument("WriteMap: grey/points size mismatch");
  if (!host_keyframe.empty() && host_keyframe.size() != points_w.size()) {
    throw std::invalid_argument("WriteMap: host_keyframe/points size mismatch");
  }
  if (!depth.empty() && depth.size() != points_w.size()) {
    throw std::invalid_argument("WriteMap: depth/points size mismatch");
  }
  std::ofstream out = Open(Path("map.ply"));
  out << "ply\nformat ascii 1.0\ncomment dvio map, world frame [m]\nelement vertex " << points_w.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!grey.empty()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!host_keyframe.empty()) out << "property int host_keyframe\n";
  if (!depth.empty()) out << "property float depth\n";
  out << "end_header\n";
  for (size_t i = 0; i < points_w.size(); ++i) {
    out << FormatDouble(points_w[i].x()) << ' ' << FormatDouble(points_w[i].y()) << ' ' << FormatDouble(points_w[i].z());
    if (!grey.empty()) out << ' ' << int{grey[i]} << ' ' << int{grey[i]} << ' ' << int{grey[i]};
    if (!host_keyframe.empty()) out << ' ' << host_keyframe[i];
    if (!depth.empty()) out << ' ' << FormatDouble(depth[i]);
    out << '\n';
  }
  out.flush();
  if (!out) throw std::runtime_error(Path("map.ply") + ": write failed");
  counts_["map_points"] = static_cast<int64_t>(points_w.size());
}

double RunOutputs::WallSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void RunOutputs::Finish(const std::string& exit_status, const std::string& message) {
  finished_ = true;
  trajectory_.flush();
  keyframes_.flush();
  timing_.flush();
  WriteSummary(exit_status, message);
}

void RunOutputs::WriteSummary(const std::string& exit_status, const std::string& message) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "command" << YAML::Value << info_.command;
  y << YAML::Key << "version" << YAML::Value << info_.version;
  y << YAML::Key << "git_revision" << YAML::Value << info_.git_revision;
  y << YAML::Key << "dataset" << YAML::Value << info_.dataset;
  y << YAML::Key << "started_utc" << YAML::Value << start_utc_;
  y << YAML::Key << "wall_time_s" << YAML::Value << WallSeconds();
  y << YAML::Key << "exit_status" << YAML::Value << exit_status;
  y << YAML::Key << "message" << YAML::Value << message;
  y << YAML::Key << "counts" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, value] : counts_) y << YAML::Key << name << YAML::Value << value;
  y << YAML::EndMap;
  if (!results_.empty()) {
    y << YAML::Key << "results" << YAML::Value << YAML::BeginMap;
    for (const auto& [name, value] : results_) y << YAML::Key << name << YAML::Value << value;
    y << YAML::EndMap;
  }
  y << YAML::Key << "options" << YAML::Value;
  if (info_.options && !info_.options.IsNull()) {
    y << info_.options;
  } else {
    y << YAML::BeginMap << YAML::EndMap;
  }
  y << YAML::EndMap;
  // Write to a temporary and rename, so a reader never sees half a summary.
  const std::string tmp = Path("summary.yaml.tmp");
  {
    std::ofstream out = Open(tmp);
    out << y.c_str() << '\n';
    out.flush();
    if (!out) throw std::runtime_error(tmp + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, Path("summary.yaml"), ec);
  if (ec) throw std::runtime_error(Path("summary.yaml") + ": cannot write: " + ec.message());
}

}  // namespace dvio
