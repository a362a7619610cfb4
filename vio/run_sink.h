// What a System emits, and where it goes: the outputs seam.
//
//   FrameRecord   one settled frame (its pose will not change any more): pose of the body
//                 in the world, state, tracking statistics, per-stage timing.
//   KeyframeRecord / MapPointRecord  the final keyframe poses and map at the end of a run
//                 (the photometric window's last estimates: after the last BA, or when the
//                 keyframe / point left the window).
//   FinalPoseRecord  every frame's pose from those final keyframe poses (the final
//                 trajectory, vio/final_trajectory.h), at the end of a run.
//   RunSummary    counts and results at the end of a run (summary.yaml's counts/results).
//   RunSink       the receiver. RunFolderSink (run_folder_sink.h) writes the run-outputs
//                 folder; a test or the Python bindings collect records in memory
//                 (MemorySink).
// A sink sees frames in time order, each exactly once, and OnFinish last.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "dvio/frontend/coarse_tracker.h"
#include "dvio/frontend/tracking_health.h"
#include "dvio/frontend/visual_odometry.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/variables.h"

namespace dvio {

struct FrameRecord {
  uint64_t id = 0;      // frame id: index of the frame in the run (0, 1, ...)
  int64_t t_ns = 0;     // image timestamp [ns]
  std::string origin;   // input item, e.g. ".../cam0/data.csv:12"
  bool has_pose = false;
  SE3 T_w_b;            // body (IMU) pose in the world (valid if has_pose)
  // Trajectory segment of the pose (valid if has_pose), 0, 1, ... in time order: poses of
  // one segment share one world frame and scale. vo: +1 per re-initialization after a
  // tracking loss (a new monocular scale); vio: +1 per backend restart after a loss longer
  // than the IMU bridge (a new visual-inertial alignment). RunFolderSink writes the
  // boundaries to segments.csv.
  int segment = 0;
  // Where the pose comes from (valid if has_pose): "vo" (the frontend's, mode vo or a vio run
  // that never aligned), "alignment" (vio: the frontend's pose through the visual-inertial
  // alignment, frames before the backend started), "backend" (the backend window's
  // estimate with a visual measurement), "imu_only" (the backend bridged a tracking loss).
  std::string pose_source;
  bool is_keyframe = false;
  FrameState state = FrameState::kInitializing;  // frontend state (ToString: frames.csv)
  std::string detail;   // frontend detail (initializer message, keyframe reason, loss cause)
  TrackingResult tracking;  // valid when state is tracked or lost
  int num_active = 0, num_immature = 0, num_reference = 0;  // frontend point counts
  FrameHealth health;  // self-checks (frontend/tracking_health.h; vio adds imu_scale)
  // vio: the backend's velocity and biases at this frame (valid if has_imu_state).
  bool has_imu_state = false;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();  // [m/s], world
  ImuBias bias;                                   // [rad/s], [m/s^2]
  double total_ms = 0.0;                                  // sum of the stages [ms]
  // Named stages, fixed order [ms]; the names are static strings (literals, the frontend's
  // FrontendStageTimes::Column), so a frame's record builds no string.
  std::vector<std::pair<const char*, double>> stages_ms;
};

struct KeyframeRecord {
  int id = 0;            // keyframe id: 0, 1, ... in creation order (MapPointRecord::host_keyframe)
  uint64_t frame_id = 0;  // FrameRecord::id of its frame
  int64_t t_ns = 0;
  SE3 T_w_b;             // final body pose in the world
};

// One frame of the final trajectory (trajectory_final.txt; vio/final_trajectory.h): its pose
// from the photometric window's final keyframe poses at the end of the run.
struct FinalPoseRecord {
  uint64_t id = 0;      // FrameRecord::id
  int64_t t_ns = 0;
  SE3 T_w_b;            // body (IMU) pose in the world
  int segment = 0;      // FrameRecord::segment (the same world frames as the online poses)
  // true: composed from the final keyframe poses (vio: through its segment's fitted Sim(3));
  // false: the online pose (no final keyframe pose or no fit for it).
  bool from_final = false;
};

struct MapPointRecord {
  Eigen::Vector3d p_w;   // world frame
  uint8_t grey = 0;      // host intensity 0-255
  int host_keyframe = 0;  // KeyframeRecord::id of its host
  double depth = 0.0;    // depth (camera z) in the host camera, final [world units]
};

struct RunSummary {
  std::map<std::string, int64_t> counts;       // frames, keyframes, initializations, ...
  std::map<std::string, std::string> results;  // initialized, losses, ...
  std::string exit_status = "ok";
  std::string message;                         // empty, or why the run is not usable
  // Per-stage time table (markdown: mean ms per frame, per keyframe, share of the total;
  // System::Finish). RunFolderSink writes it to profile.md; `dvio run --profile` prints it.
  std::string profile;
};

class RunSink {
 public:
  virtual ~RunSink() = default;
  virtual void OnFrame(const FrameRecord& frame) = 0;
  // A logged event (initialization, loss, recovery, warning); `notable` events are also
  // worth showing on the console.
  virtual void OnEvent(const std::string& line, bool notable) = 0;
  // The final keyframe poses at the end of the run, ordered by id (once, after the last
  // frame, before OnMap).
  virtual void OnKeyframes(const std::vector<KeyframeRecord>& keyframes) = 0;
  // The final trajectory, frames in id order (once, after the last frame, before
  // OnKeyframes; not called when SystemOptions::final_trajectory.enabled is false).
  virtual void OnFinalTrajectory(const std::vector<FinalPoseRecord>& poses) = 0;
  // The map at the end of the run (world frame, final depths).
  virtual void OnMap(const std::vector<MapPointRecord>& points) = 0;
  virtual void OnFinish(const RunSummary& summary) = 0;
};

// Keeps everything in memory (tests, bindings).
class MemorySink final : public RunSink {
 public:
  void OnFrame(const FrameRecord& frame) override { frames.push_back(frame); }
  void OnEvent(const std::string& line, bool /*notable*/) override { events.push_back(line); }
  void OnKeyframes(const std::vector<KeyframeRecord>& k) override { keyframes = k; }
  void OnFinalTrajectory(const std::vector<FinalPoseRecord>& p) override { final_trajectory = p; }
  void OnMap(const std::vector<MapPointRecord>& points) override {
    map_points = points;
    map.clear();
    for (const MapPointRecord& p : points) map.push_back(p.p_w);
  }
  void OnFinish(const RunSummary& s) override { summary = s; }

  std::vector<FrameRecord> frames;
  std::vector<std::string> events;
  std::vector<KeyframeRecord> keyframes;   // final keyframe poses
  std::vector<FinalPoseRecord> final_trajectory;  // trajectory_final.txt's poses
  std::vector<Eigen::Vector3d> map;        // map_points' positions
  std::vector<MapPointRecord> map_points;
  RunSummary summary;
};

}  // namespace dvio
