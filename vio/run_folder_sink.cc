#include "dvio/vio/run_folder_sink.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dvio {
namespace {

// frames.csv number: empty for NaN (not measured at this frame).
std::string Num(double v) {
  if (!std::isfinite(v)) return "";
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

}  // namespace

RunFolderSink::RunFolderSink(const std::string& out_dir, RunInfo info, const std::string& options_yaml,
                             Console console)
    : outputs_(out_dir, std::move(info)), console_(std::move(console)) {
  frames_csv_.open(outputs_.Path("frames.csv"));
  log_.open(outputs_.Path("log.txt"));
  segments_csv_.open(outputs_.Path("segments.csv"));
  if (!frames_csv_ || !log_ || !segments_csv_) {
    throw std::runtime_error(out_dir + ": cannot write frames.csv / log.txt / segments.csv");
  }
  outputs_.RegisterFile("frames.csv");
  outputs_.RegisterFile("log.txt");
  outputs_.RegisterFile("segments.csv");
  outputs_.RegisterFile("options.yaml");
  frames_csv_ << "t_ns,state,keyframe,rmse,residuals,inlier_fraction,flow_translation_px,active_points,"
                 "immature_points,reference_points,segment,pose_source,energy_ratio,active_fraction,window_scale,depth_ratio,"
                 "imu_scale,imu_rotation_deg,imu_translation_m,health\n";
  segments_csv_ << "segment,first_frame_id,first_t_ns,cause,loss_t_ns\n";
  segments_csv_.flush();
  outputs_.SetCount("segments", 0);
  outputs_.SetCount("health_flagged_frames", 0);
  std::ofstream opt(outputs_.Path("options.yaml"));
  opt << options_yaml << "\n";
  if (!opt) throw std::runtime_error(outputs_.Path("options.yaml") + ": cannot write");
}

RunFolderSink::~RunFolderSink() {
  if (finished_ || !have_frame_) return;
  outputs_.SetResult("last_settled_frame",
                     std::to_string(last_id_) + " (t_ns " + std::to_string(last_t_ns_) + ", " + last_origin_ + ")");
}

void RunFolderSink::OnFrame(const FrameRecord& f) {
  // Counts so far, so that a run that aborts still says how far it got (OnFinish replaces
  // them with the system's own).
  outputs_.AddCount("frames");
  if (f.has_pose) outputs_.AddCount("frames_with_pose");
  if (f.is_keyframe) outputs_.AddCount("keyframes");
  have_frame_ = true;
  last_id_ = f.id;
  last_t_ns_ = f.t_ns;
  last_origin_ = f.origin;
  if (f.state == FrameState::kLost) last_lost_t_ns_ = f.t_ns;
  if (f.has_pose && f.segment != last_segment_) {
    // A new segment (the first, or after a re-initialization): one row, flushed, so a
    // killed run's folder still says where its segments begin.
    const bool first = last_segment_ < 0;
    segments_csv_ << f.segment << "," << f.id << "," << f.t_ns << "," << (first ? "start" : "reinit_after_loss") << ","
                  << (first ? -1 : last_lost_t_ns_) << "\n";
    segments_csv_.flush();
    if (!first) {
      OnEvent("t_ns " + std::to_string(f.t_ns) + ": trajectory segment " + std::to_string(f.segment) +
                  " begins (its own world frame/scale; segments.csv)",
              false);
    }
    last_segment_ = f.segment;
    last_lost_t_ns_ = -1;
    outputs_.SetCount("segments", f.segment + 1);
  }
  if (f.has_pose) {
    outputs_.WriteFrame(f.t_ns, f.T_w_b);
    if (f.is_keyframe) outputs_.WriteKeyframe(f.t_ns, f.T_w_b);
  }
  if (f.has_imu_state) {
    if (!biases_csv_.is_open()) {
      biases_csv_.open(outputs_.Path("biases.csv"));
      velocities_csv_.open(outputs_.Path("velocities.csv"));
      if (!biases_csv_ || !velocities_csv_) throw std::runtime_error(outputs_.dir() + ": cannot write biases.csv");
      outputs_.RegisterFile("biases.csv");
      outputs_.RegisterFile("velocities.csv");
      biases_csv_ << "t_ns,bg_x,bg_y,bg_z,ba_x,ba_y,ba_z\n";
      velocities_csv_ << "t_ns,v_x,v_y,v_z\n";
      biases_csv_.precision(9);
      velocities_csv_.precision(9);
    }
    biases_csv_ << f.t_ns << "," << f.bias.gyro.x() << "," << f.bias.gyro.y() << "," << f.bias.gyro.z() << ","
                << f.bias.accel.x() << "," << f.bias.accel.y() << "," << f.bias.accel.z() << "\n";
    velocities_csv_ << f.t_ns << "," << f.v_w.x() << "," << f.v_w.y() << "," << f.v_w.z() << "\n";
  }
  outputs_.WriteTiming(f.t_ns, f.total_ms, f.stages_ms);
  frames_csv_ << f.t_ns << "," << ToString(f.state) << "," << (f.is_keyframe ? 1 : 0) << "," << f.tracking.rmse << ","
              << f.tracking.num_residuals << "," << f.tracking.inlier_fraction << ","
              << f.tracking.flow_translation << "," << f.num_active << "," << f.num_immature << ","
              << f.num_reference << "," << (f.has_pose ? f.segment : -1) << ",";
  // The string columns streamed as they are (a `cond ? string : ""` would copy them per frame).
  if (f.has_pose) frames_csv_ << f.pose_source;
  frames_csv_ << "," << Num(f.health.energy_ratio) << ","
              << Num(f.health.active_fraction) << "," << Num(f.health.window_scale) << ","
              << Num(f.health.depth_ratio) << "," << Num(f.health.imu_scale) << ","
              << Num(f.health.imu_rotation_deg) << "," << Num(f.health.imu_translation_m) << ",";
  if (f.health.flags.empty()) {
    frames_csv_ << "ok\n";
  } else {
    frames_csv_ << f.health.flags << "\n";
  }
  if (!f.health.flags.empty()) {
    outputs_.AddCount("health_flagged_frames");
    if (!flagged_) {
      flagged_ = true;
      outputs_.SetResult("health_first_flag", std::to_string(f.t_ns) + ": " + f.health.flags + " (frame " +
                                                  std::to_string(f.id) + ")");
      OnEvent("t_ns " + std::to_string(f.t_ns) + ": health check flagged " + f.health.flags +
                  " (frames.csv health column; the trajectory may be drifting)",
              true);
    }
  }
  frames_csv_.flush();
}

void RunFolderSink::OnEvent(const std::string& line, bool notable) {
  log_ << line << "\n";
  log_.flush();
  if (notable && console_) console_(line);
}

void RunFolderSink::OnKeyframes(const std::vector<KeyframeRecord>& keyframes) {
  std::vector<std::pair<int64_t, SE3>> lines;
  for (const KeyframeRecord& k : keyframes) lines.emplace_back(k.t_ns, k.T_w_b);
  outputs_.RewriteKeyframes(lines);
}

void RunFolderSink::OnFinalTrajectory(const std::vector<FinalPoseRecord>& poses) {
  std::vector<std::pair<int64_t, SE3>> lines;
  lines.reserve(poses.size());
  for (const FinalPoseRecord& p : poses) lines.emplace_back(p.t_ns, p.T_w_b);
  outputs_.WriteFinalTrajectory(lines);
}

void RunFolderSink::OnMap(const std::vector<MapPointRecord>& points) {
  if (points.empty()) return;
  std::vector<Eigen::Vector3d> p_w;
  std::vector<uint8_t> grey;
  std::vector<int> host;
  std::vector<double> depth;
  for (const MapPointRecord& p : points) {
    p_w.push_back(p.p_w);
    grey.push_back(p.grey);
    host.push_back(p.host_keyframe);
    depth.push_back(p.depth);
  }
  outputs_.WriteMap(p_w, grey, host, depth);
}

void RunFolderSink::OnFinish(const RunSummary& summary) {
  finished_ = true;
  for (const auto& [name, value] : summary.counts) outputs_.SetCount(name, value);
  for (const auto& [name, value] : summary.results) outputs_.SetResult(name, value);
  log_.flush();
  frames_csv_.flush();
  segments_csv_.flush();
  if (biases_csv_.is_open()) {
    biases_csv_.flush();
    velocities_csv_.flush();
  }
  if (!summary.profile.empty()) {
    std::ofstream profile(outputs_.Path("profile.md"));
    profile << summary.profile;
    if (!profile) throw std::runtime_error(outputs_.Path("profile.md") + ": cannot write");
    outputs_.RegisterFile("profile.md");
  }
  outputs_.Finish(summary.exit_status, summary.message);
}

}  // namespace dvio
