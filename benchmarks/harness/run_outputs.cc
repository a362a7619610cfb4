// Run-outputs writer; the contract is in run_outputs.h.
#include "dvio/benchmarks/harness/run_outputs.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <ctime>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string_view>
#include <system_error>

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

std::string HostName() {
  char buffer[256] = {0};
  if (gethostname(buffer, sizeof(buffer) - 1) != 0) return "unknown";
  return buffer;
}

std::string MakeRunId(const std::string& start_utc) {
  std::string compact;
  for (char c : start_utc) {
    if (c != '-' && c != ':') compact += c;
  }
  // Not a seed of any result: only makes two runs started in the same second distinct.
  std::random_device device;
  char suffix[8];
  std::snprintf(suffix, sizeof(suffix), "%04x", static_cast<unsigned>(device() & 0xffffu));
  return compact + "-" + HostName() + "-" + std::to_string(static_cast<long long>(getpid())) + "-" + suffix;
}

// A plain file name (no folder part, not . or ..): the only names a manifest may hold.
bool IsPlainName(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos;
}

// The manifest of DIR/summary.yaml (empty if there is none or it is unreadable).
std::vector<std::string> ManifestNames(const fs::path& dir) {
  std::vector<std::string> names;
  try {
    const YAML::Node root = YAML::LoadFile((dir / "summary.yaml").string());
    const YAML::Node files = root["files"];
    if (files && files.IsMap()) {
      for (const auto& entry : files) names.push_back(entry.first.as<std::string>());
    }
  } catch (const std::exception&) {
  }
  return names;
}

bool ProcessGone(int64_t pid) {
  if (pid <= 0) return false;
  return kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

}  // namespace

const std::vector<std::string>& RunContractFiles() {
  static const std::vector<std::string> files = {
      "trajectory.txt", "keyframes.txt", "map.ply",   "timing.csv", "summary.yaml", "summary.yaml.tmp",
      "frames.csv",     "log.txt",       "options.yaml", "biases.csv", "velocities.csv", "eval.png", "eval.json",
      "segments.csv",   "trajectory_final.txt"};
  return files;
}

std::vector<std::string> ClearRunFolder(const std::string& dir) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return removed;
  std::vector<std::string> names = RunContractFiles();
  for (const std::string& name : ManifestNames(dir)) {
    if (IsPlainName(name) && std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  for (const std::string& name : names) {
    const fs::path path = fs::path(dir) / name;
    if (fs::is_regular_file(path, ec) || fs::is_symlink(path, ec)) {
      if (!fs::remove(path, ec) || ec) throw std::runtime_error(path.string() + ": cannot remove the earlier run's file: " + ec.message());
      removed.push_back(name);
    }
  }
  return removed;
}

RunStatus ReadRunStatus(const std::string& dir) {
  RunStatus status;
  const fs::path summary = fs::path(dir) / "summary.yaml";
  std::error_code ec;
  if (!fs::exists(summary, ec)) {
    status.error = summary.string() + ": no summary (not a dvio run folder, or the run never started)";
    return status;
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(summary.string());
    status.has_summary = true;
    status.exit_status = root["exit_status"].as<std::string>("");
    status.message = root["message"].as<std::string>("");
    status.run_id = root["run_id"].as<std::string>("");
    status.host = root["host"].as<std::string>("");
    status.pid = root["pid"].as<int64_t>(0);
  } catch (const std::exception& e) {
    status.error = summary.string() + ": unreadable: " + e.what();
    return status;
  }
  if (status.exit_status == "running" && status.host == HostName() && ProcessGone(status.pid)) {
    status.exit_status = "killed";
    status.message = "the run's process (pid " + std::to_string(status.pid) +
                     ") is gone without finishing (killed or crashed); its outputs stop where it stopped";
  }
  const YAML::Node files = root["files"];
  if (!files || !files.IsMap()) {
    status.stale.push_back("summary.yaml: no files: manifest (written by a dvio older than run ownership)");
    return status;
  }
  std::map<std::string, int64_t> manifest;
  for (const auto& entry : files) manifest[entry.first.as<std::string>()] = entry.second.as<int64_t>(-1);
  // A live run's files grow after its summary was written: sizes are checked once it ended.
  const bool ended = status.exit_status != "running" && status.exit_status != "killed";
  for (const std::string& name : RunContractFiles()) {
    if (name == "summary.yaml" || name == "summary.yaml.tmp" || name == "eval.png" || name == "eval.json") continue;
    const fs::path path = fs::path(dir) / name;
    if (!fs::is_regular_file(path, ec)) continue;
    const auto it = manifest.find(name);
    if (it == manifest.end()) {
      status.stale.push_back(name + ": not written by this run (" + status.run_id + ")");
    } else if (ended) {
      const auto bytes = static_cast<int64_t>(fs::file_size(path, ec));
      if (bytes != it->second) {
        status.stale.push_back(name + ": " + std::to_string(bytes) + " bytes, summary says " + std::to_string(it->second));
      }
    }
  }
  return status;
}

void UpdateRunSummary(const std::string& dir, const std::string& exit_status, const std::string& message,
                      const std::map<std::string, std::string>& extra_results) {
  const fs::path summary = fs::path(dir) / "summary.yaml";
  YAML::Node root = YAML::LoadFile(summary.string());
  root["exit_status"] = exit_status;
  if (!message.empty()) root["message"] = message;
  for (const auto& [name, value] : extra_results) root["results"][name] = value;
  if (root["files"] && root["files"].IsMap()) {
    for (auto entry : root["files"]) {
      const fs::path path = fs::path(dir) / entry.first.as<std::string>();
      std::error_code ec;
      if (fs::is_regular_file(path, ec)) entry.second = static_cast<int64_t>(fs::file_size(path, ec));
    }
  }
  YAML::Emitter y;
  y << root;
  const fs::path tmp = fs::path(dir) / "summary.yaml.tmp";
  {
    std::ofstream out = Open(tmp.string());
    out << y.c_str() << '\n';
    out.flush();
    if (!out) throw std::runtime_error(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, summary, ec);
  if (ec) throw std::runtime_error(summary.string() + ": cannot write: " + ec.message());
}

RunOutputs::RunOutputs(const std::string& out_dir, RunInfo info)
    : dir_(out_dir), info_(std::move(info)), start_(std::chrono::steady_clock::now()), start_utc_(UtcNow()) {
  run_id_ = MakeRunId(start_utc_);
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) throw std::runtime_error(dir_ + ": cannot create output folder: " + ec.message());
  ClearRunFolder(dir_);
  files_ = {"trajectory.txt", "keyframes.txt", "timing.csv"};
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

namespace {
// A TUM line and its newline through a stack buffer (a line per frame, no string built).
void PutTumLine(std::ostream& out, int64_t t_ns, const SE3& T_w_b) {
  char line[kTumLineMax + 1];
  char* end = FormatTumLineTo(line, line + kTumLineMax, t_ns, T_w_b);
  *end++ = '\n';
  out.write(line, end - line);
}
}  // namespace

void RunOutputs::WriteFrame(int64_t t_ns, const SE3& T_w_b) {
  PutTumLine(trajectory_, t_ns, T_w_b);
  trajectory_ << std::flush;
  if (!trajectory_) throw std::runtime_error(Path("trajectory.txt") + ": write failed");
}

void RunOutputs::WriteKeyframe(int64_t t_ns, const SE3& T_w_b) {
  PutTumLine(keyframes_, t_ns, T_w_b);
  keyframes_ << std::flush;
  if (!keyframes_) throw std::runtime_error(Path("keyframes.txt") + ": write failed");
}

void RunOutputs::WriteTiming(int64_t t_ns, double total_ms,
                             const std::vector<std::pair<const char*, double>>& stages_ms) {
  if (!timing_header_written_) {
    timing_ << "t_ns,total_ms";
    for (const auto& [stage, ms] : stages_ms) {
      const std::string_view name(stage);
      // The unit suffix once: a stage already named "<x>_ms" keeps its name (issue 16: the
      // columns used to come out as preprocess_ms_ms).
      const bool has_unit = name.size() >= 3 && name.compare(name.size() - 3, 3, "_ms") == 0;
      timing_ << ',' << name << (has_unit ? "" : "_ms");
      timing_stages_.emplace_back(name);
    }
    timing_ << '\n';
    timing_header_written_ = true;
  } else {
    bool same = stages_ms.size() == timing_stages_.size();
    for (size_t i = 0; same && i < stages_ms.size(); ++i) same = stages_ms[i].first == timing_stages_[i];
    if (!same) throw std::invalid_argument("WriteTiming: stage names differ from the first row's");
  }
  // The numbers through a stack buffer (FormatDouble's string allocates past 15 characters).
  char number[32];
  timing_ << t_ns << ',';
  timing_.write(number, FormatDoubleTo(number, number + sizeof(number), total_ms) - number);
  for (const auto& stage : stages_ms) {
    timing_ << ',';
    timing_.write(number, FormatDoubleTo(number, number + sizeof(number), stage.second) - number);
  }
  timing_ << '\n' << std::flush;
}

void RunOutputs::RewriteKeyframes(const std::vector<std::pair<int64_t, SE3>>& keyframes) {
  keyframes_.close();
  keyframes_ = Open(Path("keyframes.txt"));
  keyframes_ << "# timestamp[s] tx ty tz qx qy qz qw (keyframe T_w_b, final)\n";
  for (const auto& [t_ns, T_w_b] : keyframes) PutTumLine(keyframes_, t_ns, T_w_b);
  keyframes_.flush();
  if (!keyframes_) throw std::runtime_error(Path("keyframes.txt") + ": write failed");
}

void RunOutputs::WriteFinalTrajectory(const std::vector<std::pair<int64_t, SE3>>& poses) {
  std::ofstream out = Open(Path("trajectory_final.txt"));
  out << "# timestamp[s] tx ty tz qx qy qz qw (T_w_b, body = IMU; final: from the final keyframe poses)\n";
  for (const auto& [t_ns, T_w_b] : poses) PutTumLine(out, t_ns, T_w_b);
  out.flush();
  if (!out) throw std::runtime_error(Path("trajectory_final.txt") + ": write failed");
  RegisterFile("trajectory_final.txt");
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
  // Each line through a stack buffer (FormatDoubleTo, std::to_chars for the integers), as
  // PutTumLine: the same bytes as the stream insertions of FormatDouble's strings, which took
  // ~90 ms for a 217k-point map (1 % of a 30 s run).
  auto put_int = [](char* p, char* end, int v) {
    const std::to_chars_result r = std::to_chars(p, end, v);
    if (r.ec != std::errc()) throw std::length_error("WriteMap: line buffer too short");
    return r.ptr;
  };
  char line[256];
  char* const end = line + sizeof(line);
  for (size_t i = 0; i < points_w.size(); ++i) {
    char* p = FormatDoubleTo(line, end, points_w[i].x());
    *p++ = ' ';
    p = FormatDoubleTo(p, end, points_w[i].y());
    *p++ = ' ';
    p = FormatDoubleTo(p, end, points_w[i].z());
    if (!grey.empty()) {
      for (int c = 0; c < 3; ++c) {
        *p++ = ' ';
        p = put_int(p, end, int{grey[i]});
      }
    }
    if (!host_keyframe.empty()) {
      *p++ = ' ';
      p = put_int(p, end, host_keyframe[i]);
    }
    if (!depth.empty()) {
      *p++ = ' ';
      p = FormatDoubleTo(p, end, depth[i]);
    }
    *p++ = '\n';
    out.write(line, p - line);
  }
  out.flush();
  if (!out) throw std::runtime_error(Path("map.ply") + ": write failed");
  RegisterFile("map.ply");
  counts_["map_points"] = static_cast<int64_t>(points_w.size());
}

void RunOutputs::RegisterFile(const std::string& file) {
  if (!IsPlainName(file)) throw std::invalid_argument("RegisterFile: '" + file + "' is not a plain file name");
  if (std::find(files_.begin(), files_.end(), file) == files_.end()) files_.push_back(file);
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
  y << YAML::Key << "run_id" << YAML::Value << run_id_;
  y << YAML::Key << "host" << YAML::Value << HostName();
  y << YAML::Key << "pid" << YAML::Value << static_cast<long long>(getpid());
  y << YAML::Key << "started_utc" << YAML::Value << start_utc_;
  y << YAML::Key << "wall_time_s" << YAML::Value << WallSeconds();
  y << YAML::Key << "exit_status" << YAML::Value << exit_status;
  y << YAML::Key << "message" << YAML::Value << message;
  y << YAML::Key << "counts" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, value] : counts_) y << YAML::Key << name << YAML::Value << value;
  y << YAML::EndMap;
  y << YAML::Key << "skipped" << YAML::Value << YAML::BeginMap;
  for (const auto& [cause, n] : skipped_) y << YAML::Key << cause << YAML::Value << n;
  y << YAML::EndMap;
  if (!results_.empty()) {
    y << YAML::Key << "results" << YAML::Value << YAML::BeginMap;
    for (const auto& [name, value] : results_) y << YAML::Key << name << YAML::Value << value;
    y << YAML::EndMap;
  }
  y << YAML::Key << "files" << YAML::Value << YAML::BeginMap;
  for (const std::string& file : files_) {
    std::error_code ec;
    const auto bytes = fs::file_size(Path(file), ec);
    y << YAML::Key << file << YAML::Value << (ec ? int64_t{-1} : static_cast<int64_t>(bytes));
  }
  y << YAML::EndMap;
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
