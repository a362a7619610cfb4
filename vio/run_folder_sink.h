// The run-outputs folder as a RunSink (benchmarks/harness/run_outputs.h's contract, plus):
//   frames.csv   per frame: state, keyframe, tracking statistics, point counts, segment, the
//                health measures (frontend/tracking_health.h; empty = not measured) and
//                `health` (ok or the flags); summary counts.health_flagged_frames and
//                results.health_first_flag
//   log.txt      every event (initialization, loss, recovery, warnings)
//   options.yaml the options of the run (written by the constructor)
//   biases.csv, velocities.csv  (vio) per frame with an IMU state: t_ns, gyro and accel
//                bias [rad/s, m/s^2]; t_ns, world velocity [m/s]
//   segments.csv one row per trajectory segment (FrameRecord::segment), written when its
//                first pose is: segment,first_frame_id,first_t_ns,cause,loss_t_ns with cause
//                `start` (the first) or `reinit_after_loss` (loss_t_ns: the last lost
//                frame before it, -1 if none). A segment runs until the next row's
//                first_t_ns; poses of different segments have different world frames or
//                scales (`dvio eval --per-segment` aligns each on its own).
//   trajectory_final.txt  every frame's pose from the final keyframe poses, written at the end
//                (vio/final_trajectory.h; DSO's and DM-VIO's result file)
// trajectory.txt / keyframes.txt / timing.csv / map.ply / summary.yaml via RunOutputs.
// `console` receives the notable events (the command prints them on stderr).
#pragma once

#include <fstream>
#include <functional>
#include <string>

#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/vio/run_sink.h"

namespace dvio {

class RunFolderSink final : public RunSink {
 public:
  using Console = std::function<void(const std::string&)>;
  // Creates the folder (RunOutputs), frames.csv, log.txt and options.yaml (`options_yaml`
  // verbatim). Throws std::runtime_error naming the file it cannot write.
  RunFolderSink(const std::string& out_dir, RunInfo info, const std::string& options_yaml, Console console = nullptr);
  // A run that ends without OnFinish (an exception) gets results.last_settled_frame (id, t_ns,
  // input item of the last frame written) before RunOutputs writes its "aborted" summary.
  ~RunFolderSink() override;

  void OnFrame(const FrameRecord& frame) override;
  void OnEvent(const std::string& line, bool notable) override;
  // Replaces the online keyframes.txt by the final keyframe poses.
  void OnKeyframes(const std::vector<KeyframeRecord>& keyframes) override;
  // trajectory_final.txt (TUM, like trajectory.txt).
  void OnFinalTrajectory(const std::vector<FinalPoseRecord>& poses) override;
  // map.ply with grey, host keyframe and depth per point.
  void OnMap(const std::vector<MapPointRecord>& points) override;
  void OnFinish(const RunSummary& summary) override;

  RunOutputs& outputs() { return outputs_; }

 private:
  RunOutputs outputs_;
  std::ofstream frames_csv_, log_;
  std::ofstream biases_csv_, velocities_csv_;  // vio: opened with the first IMU state
  std::ofstream segments_csv_;
  int last_segment_ = -1;       // segment of the last pose written
  bool flagged_ = false;        // a health flag was seen (summary results.health_first_flag)
  int64_t last_lost_t_ns_ = -1;  // last frame in state "lost" since the last pose's segment began
  Console console_;
  bool finished_ = false;
  bool have_frame_ = false;
  uint64_t last_id_ = 0;
  int64_t last_t_ns_ = 0;
  std::string last_origin_;
};

}  // namespace dvio
