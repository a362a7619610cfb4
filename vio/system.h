// The dvio system: the per-frame loop a program, a test, the bench and the bindings drive
// the same way.
//
//   SensorSource --(AddImu / AddImage)--> System --(FrameRecord, events, map, summary)--> RunSink
//
// Per image: preprocessing (undistortion to the pinhole target, photometric correction;
// frontend/image_preprocessor.h), then the frontend (frontend/visual_odometry.h). Settled
// frames (their pose final) go to the sink in time order; frames the monocular initializer
// holds are emitted once it succeeds (or gives up on them).
//
// Mode "vo": monocular direct VO, world = the first frame's body frame, arbitrary scale.
//
// Mode "vio" (needs IMU samples): the frontend and the tightly coupled backend window
// (backend/sliding_window.h) exchange poses through one seam, per frame id:
//   prediction   IMU since the backend's newest state, preintegrated from its estimate
//                (pose, velocity, bias) -> the camera pose -> VisualOdometry::AddFrame's
//                start for the coarse tracker (options.imu_prediction);
//   measurement  the tracker's T_cur_ref, its Gauss-Newton Hessian and verdict, taken in
//                the tracked-pose hook (before depth tracing and the keyframe decision) ->
//                RelativePoseMeasurement (T_ref_cur, CAMERA frames, translation in metres)
//                against the frontend's tracking reference keyframe, which is always the
//                backend's reference keyframe (BackendOptions::external_keyframes: a new
//                frontend keyframe is MarkNewestKeyframe'd in the backend);
//   estimate     the backend's pose goes back through the hook: the frame's pose in the
//                frontend (depth tracing, a new keyframe's start) is the backend's.
// The frontend keeps its own world and units; a fixed Sim(3) from the visual-inertial
// alignment (scale, gravity rotation; vio/vi_initializer.h) maps it to the metric,
// gravity-aligned world (p_w = s R_w_wf p_wf + t_w_wf). Since frames and keyframes enter
// the frontend at backend poses, the frontend's map follows the metric scale (its unit is
// 1/s metres). Before the alignment the frontend runs as VO; its frames get metric poses
// from the alignment; afterwards every output pose is the backend's (body frame, the
// estimate when the frame left the window). A frame the tracker loses is propagated by
// the IMU alone (backend without measurement) until the frontend re-initializes; the new
// segment's Sim(3) maps its first keyframe onto the backend's pose (same world, scale kept).
//
// Frames get ids 0, 1, 2, ... in input order (FrameRecord::id), the same ids the frontend
// uses (FrameOutput index).
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvio/camera/camera_model.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/photometric_calibration.h"
#include "dvio/frontend/visual_odometry.h"
#include "dvio/io/calibration.h"
#include "dvio/io/imu_data.h"
#include "dvio/backend/sliding_window.h"
#include "dvio/vio/final_trajectory.h"
#include "dvio/vio/run_sink.h"
#include "dvio/vio/seam.h"
#include "dvio/vio/vi_initializer.h"

namespace dvio {

struct SystemOptions {
  std::string mode = "vo";  // "vo": monocular direct visual odometry; "vio": + IMU (see above)
  int pinhole_width = 640;  // undistorted pinhole target size [px]
  int pinhole_height = 480;
  ImagePreprocessorOptions preprocess;  // photometric correction + undistortion kernel
  VisualOdometryOptions frontend;
  // vio only. backend.T_b_c is replaced by the camera calibration's; backend.imu's noise
  // comes from the caller (dvio run: the dataset's imu0/sensor.yaml);
  // backend.external_keyframes is forced true.
  BackendOptions backend = DefaultVioBackendOptions();
  ViInitOptions init;
  bool imu_prediction = true;   // IMU-predicted pose as the tracker's start (false: ablation)
  bool tracking_factor = true;  // dense-tracking factor into the backend (false: ablation)
  // What the backend sends back into the frontend for a tracked frame (depth tracing, the
  // keyframe decision, a new keyframe's pose):
  //   "relative"  the backend's motion from the reference keyframe, in frontend units,
  //               composed onto the frontend's own pose of that keyframe (the map stays
  //               consistent with the photometric window's keyframe poses; the IMU-fused
  //               metric translation still sets where new keyframes go);
  //   "absolute"  the backend's world pose through the Sim(3) (frames and photometric
  //               window disagree by whatever the BA moved the keyframes);
  //   "none"      the frontend stays pure VO; only the output is fused (ablation).
  // Measured on the default rendered flight: relative/absolute/none in reports/vio.md.
  std::string pose_feedback = "relative";
  // Tracking loss: the IMU alone bridges at most this long [s]; longer, the frames get no
  // pose until the frontend re-initializes (and the backend restarts from a new alignment).
  double max_imu_only_s = 2.0;
  // A visual re-initialization while the backend runs: the new segment's scale is the
  // backend's (IMU-propagated) camera displacement over the initializer's frames divided
  // by the frontend's, if the former exceeds this [m]; else the previous scale is kept.
  double reinit_min_baseline_m = 0.05;
  // ... and is rejected (the frontend initializes again, the IMU bridges) when its relative
  // rotation over the initializer's frames differs from the gyro's by more than this [deg].
  // Measured (V1_01_s4 replay, 5 noise frames / 1 s blackout, simulated and real IMU): a map
  // initialized on a noise frame 61-80 deg, good re-initializations 0.16-0.24 deg. 0: off.
  double reinit_max_rotation_deg = 3.0;
  // The first alignment checks only its window (init.max_window_s); the segment's earlier
  // frames get poses through its Sim(3) only back to the first frame whose rotation to the
  // window's first frame differs from the gyro's by more than this [deg] (earlier ones get
  // no pose). Measured: MH_02_full's initializer (rmse 10, 20 rejected alignments) left
  // 314 such frames 74 deg rms off (SE(3) ATE 0.67 m on them). 0: off (all are posed).
  double pre_alignment_max_rotation_deg = 3.0;
  // Health (issue 17): at each keyframe, the backend's camera path over the last
  // imu_scale_keyframes keyframe intervals divided by the tracker's (visual) path over the
  // same intervals (in metres through the alignment scale): FrameHealth::imu_scale, flagged
  // "imu_scale" beyond a factor 1 + max_imu_scale_error. Needs imu_scale_min_path_m of path.
  int imu_scale_keyframes = 10;        // [keyframes]
  double imu_scale_min_path_m = 0.3;   // [m]
  double max_imu_scale_error = 0.15;   // [-]
  // IMU-consistency gate of the dense-tracking measurements (a map initialized on garbage,
  // e.g. noise frames, tracks "well" against itself and pulls the backend): a tracked
  // T_ref_cur is not given to the backend (the frame is IMU-only; frames.csv
  // imu_rotation_deg / imu_translation_m, flag "imu_gate", summary counts tracking_gated) when
  // - its rotation differs from the gyro's (newest bias, reference keyframe's time to the
  //   frame's, camera frames) by more than tracking_gate_max_rotation_deg, or
  // - its translation (alignment scale, metres) differs from the IMU's prediction from the
  //   backend's reference keyframe state by more than tracking_gate_max_translation_m +
  //   tracking_gate_max_translation_rel x the predicted translation.
  // 0 turns a test off (the statistics are still written). Measured (V1_01_s4 replay):
  // clean max 0.02 deg with the simulated IMU, 0.25 deg with the real one.
  double tracking_gate_max_rotation_deg = 2.0;      // [deg]
  double tracking_gate_max_translation_m = 0.0;     // [m] (off: see below)
  double tracking_gate_max_translation_rel = 0.3;   // [-]
  // Scale refresh: the alignment's scale is the frontend-to-metric factor of every later
  // dense-tracking measurement and is otherwise kept until a re-initialization, while the
  // first alignment's few seconds leave it 1-4 % off (the ten replay segments) and monocular
  // scale drifts. Every scale_refresh_interval_s [s] (at a keyframe; 0: off) the closed-form
  // alignment (init's options) is solved again over the frontend's poses of the last
  // scale_refresh_window_s [s] of its segment with the IMU between them, from the backend's
  // gyro bias; a result with relative sigma below scale_refresh_max_rel_sigma [-] and a
  // change below scale_refresh_max_change [-] (relative; larger is logged and refused, except
  // after a re-initialization, whose scale from the IMU-propagated baseline has no quality
  // measure and is replaced by the first good refresh whatever the change) replaces the
  // scale, re-anchored at the current frame (the metric trajectory stays continuous; only
  // later measurements change).
  double scale_refresh_interval_s = 2.0;
  double scale_refresh_window_s = 10.0;
  double scale_refresh_max_rel_sigma = 0.01;
  double scale_refresh_max_change = 0.1;
  // A provisional scale (a re-initialization's, from the IMU-propagated baseline over the
  // initializer's frames: no quality measure) is replaced by a refresh below this relative
  // sigma [-] instead (the first alignment's relaxed acceptance, init.relaxed_scale_rel_sigma,
  // by default). Measured (field scene, MH_05 from 30 s, `--mode vio`, held out): after the
  // loss at 17 s the re-initialization's scale was 4.3 % off and the refreshes, at rel. sigma
  // 0.010-0.013 for 8.6 s, were rejected at 0.01, so the 4 % stayed until 10 s of frames had
  // accumulated.
  double scale_refresh_provisional_max_rel_sigma = 0.02;
  // Fraction of the (log) change applied per refresh: 1 replaces the scale, smaller values
  // smooth successive estimates (each re-anchoring bends the trajectory's shape a little).
  double scale_refresh_gain = 1.0;
  // The process's allocator policy (issue 14), applied by the program that runs the System
  // (`dvio run` does, before the System starts: RetainFreedMemory in vio/runner.h; a library
  // caller decides for its own process; the System itself does not touch it): freed blocks
  // stay in glibc's heap for reuse instead of going back to the kernel and being faulted in
  // again. Results are the same either way; measured in docs/DESIGN.md ("Page faults").
  bool retain_freed_memory = true;
  // The final trajectory (trajectory_final.txt; vio/final_trajectory.h): every frame from
  // the final keyframe poses at the end of the run; in vio also keyframes.txt and map.ply go
  // through its fitted Sim(3) per segment (else: the backend's online poses, the last map_).
  FinalTrajectoryOptions final_trajectory;
  // Tracker Hessian (photometric, correlated pixels) -> information: see
  // backend.relative_pose.information_scale.

  static BackendOptions DefaultVioBackendOptions();

  // The field list (config/options.h): the frontend's sections at the root, `backend:`, and
  // `vio:` (these fields and init's). mode and the pinhole size come from the command line.
  template <typename V>
  void VisitFields(V& v) {
    v.Skip(mode);
    v.Skip(pinhole_width);
    v.Skip(pinhole_height);
    v.Inline(frontend);
    v.Section("preprocess", preprocess, "photometric correction + undistortion (frontend/image_preprocessor.h)");
    v.Section("backend", backend, "the backend window (backend/options_yaml.h), vio only");
    v.Section("final", final_trajectory, "final trajectory from the final keyframe poses (vio/final_trajectory.h)");
    v.Group("process", "the program's runtime (applied by dvio run, not by the System)", [&](auto& g) {
      g("retain_freed_memory", retain_freed_memory, "",
        "glibc keeps freed memory for reuse (mmap threshold 32 MiB, trim threshold 1 GiB; same results)");
    });
    v.Group("vio", "the system layer (vio/system.h), vio only", [&](auto& g) {
      g("imu_prediction", imu_prediction, "", "IMU-predicted pose as the tracker's start");
      g("tracking_factor", tracking_factor, "", "dense-tracking factor into the backend");
      g("pose_feedback", pose_feedback, "", "backend pose into the frontend",
        opt::OneOf{{"relative", "absolute", "none"}});
      g("max_imu_only_s", max_imu_only_s, "s", "IMU-only bridge of a tracking loss", opt::Min(0));
      g("reinit_min_baseline_m", reinit_min_baseline_m, "m", "re-initialization scale from the IMU above this",
        opt::Min(0));
      g("reinit_max_rotation_deg", reinit_max_rotation_deg, "deg",
        "reject a re-initialization whose rotation is this far from the gyro's, 0: off", opt::Min(0));
      g("pre_alignment_max_rotation_deg", pre_alignment_max_rotation_deg, "deg",
        "pose frames before the alignment window while their rotation is this close to the gyro's, 0: all",
        opt::Min(0));
      g("imu_scale_keyframes", imu_scale_keyframes, "keyframes", "summed in the visual-vs-IMU scale check",
        opt::Min(1));
      g("imu_scale_min_path_m", imu_scale_min_path_m, "m", "the scale check needs this much visual path",
        opt::Above(0));
      g("max_imu_scale_error", max_imu_scale_error, "-", "flag imu_scale beyond a factor 1 + this", opt::Above(0));
      g("tracking_gate_max_rotation_deg", tracking_gate_max_rotation_deg, "deg",
        "drop a tracking measurement whose rotation is this far from the gyro's, 0: off", opt::Min(0));
      g("tracking_gate_max_translation_m", tracking_gate_max_translation_m, "m",
        "... or whose translation is this far from the IMU's prediction (+ the relative part), 0: off",
        opt::Min(0));
      g("tracking_gate_max_translation_rel", tracking_gate_max_translation_rel, "-",
        "relative part of the translation gate (x the predicted translation)", opt::Min(0));
      g("scale_refresh_interval_s", scale_refresh_interval_s, "s", "re-solve the alignment's scale this often, 0: off",
        opt::Min(0));
      g("scale_refresh_window_s", scale_refresh_window_s, "s", "over the frontend's poses of this long", opt::Above(0));
      g("scale_refresh_max_rel_sigma", scale_refresh_max_rel_sigma, "-", "accept a refreshed scale below this",
        opt::Above(0));
      g("scale_refresh_provisional_max_rel_sigma", scale_refresh_provisional_max_rel_sigma, "-",
        "replace a re-initialization's scale by a refresh below this", opt::Above(0));
      g("scale_refresh_max_change", scale_refresh_max_change, "-", "refuse a relative change above this",
        opt::Above(0));
      g("scale_refresh_gain", scale_refresh_gain, "-", "fraction of the log change applied per refresh",
        opt::Above(0), opt::Max(1));
      g.Inline(init);
    });
  }
};

// Throws std::invalid_argument naming the option if `options` is not usable.
void ValidateSystemOptions(const SystemOptions& options);
inline void ValidateOptions(const SystemOptions& options) { ValidateSystemOptions(options); }

class System {
 public:
  // `camera`: the source camera's calibration (model, intrinsics, T_b_c); `sink` receives
  // the outputs and must outlive the System.
  System(const SystemOptions& options, const CameraCalibration& camera, const PhotometricCalibration& photometric,
         RunSink* sink);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  const SystemOptions& options() const { return options_; }
  const CameraModel& source_camera() const { return *source_camera_; }
  const PinholeCamera& camera() const { return preprocessor_->target(); }  // the frontend's pinhole
  const VisualOdometry& frontend() const { return *vo_; }

  // One IMU sample (time order). Mode "vo" ignores it.
  void AddImu(const ImuSample& sample);
  // One raw image (the source camera's size and type), in time order. `origin` names the
  // input item in messages; `read_ms` is the time spent reading/decoding it (timing.csv).
  void AddImage(int64_t t_ns, const cv::Mat& raw, const std::string& origin, double read_ms = 0.0);
  // Real-time playback (RunLoopOptions::realtime): an image that arrived while the system
  // was still busy and was not processed. Counted (summary frames_dropped_realtime), logged;
  // it gets no frame id and no pose.
  void DropImage(int64_t t_ns, const std::string& origin);
  // End of input: emits the remaining frames and the map, then the summary (returned and
  // given to the sink). Call once. `ended_early`: why the input ended before the source's end
  // (empty: it did not), recorded as results.ended_early.
  RunSummary Finish(const std::string& ended_early = "");

  size_t num_frames() const { return records_.size(); }
  // vio: the backend (null before the visual-inertial alignment).
  const SlidingWindowBackend* backend() const { return backend_.get(); }

 private:
  struct VioFrame {
    bool has_state = false;  // metric pose (and v, bias) known
    SE3 T_w_b;
    Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
    ImuBias bias;
    bool in_backend = false;  // its estimate lives in the backend's history
    size_t history_index = 0;
    bool imu_only = false;
    int segment = 0;  // metric world it lives in: the number of backend restarts before it
    double imu_scale = std::numeric_limits<double>::quiet_NaN();  // health at keyframes
    double imu_rotation_deg = std::numeric_limits<double>::quiet_NaN();  // tracked vs gyro rotation
    double imu_translation_m = std::numeric_limits<double>::quiet_NaN();  // tracked vs IMU translation
    bool gated = false;  // its tracking measurement failed the IMU-consistency gate
    bool from_alignment = false;  // VO pose through the alignment's Sim(3) (before the backend)
    bool from_vo = false;         // the alignment never succeeded: the VO's pose as is
  };

  void EmitSettled(size_t upto);
  SE3 BodyPose(const SE3& T_w_c) const;
  // vio
  void AddImageVio(size_t index, int64_t t_ns, const cv::Mat& img, double* frontend_ms, double* backend_ms,
                   double* init_ms);
  std::optional<SE3> PredictFrontendCamera(int64_t t_ns);
  std::optional<SE3> OnTracked(size_t index, const FrameOutput& tracked);
  void AddBackendFrame(size_t index, int64_t t_ns, const std::optional<RelativePoseMeasurement>& m);
  void TryAlignment(size_t index);
  void UpdateImuScaleCheck(size_t index);  // a new keyframe: FrameHealth::imu_scale
  // The frontend re-initialized (frame index is its new keyframe): maps its segment onto the
  // backend's pose of the frame, or rejects it (false: vo_->Reinitialize()) when its rotation
  // disagrees with the gyro's (reinit_max_rotation_deg).
  bool JoinReinitializedSegment(size_t index, int64_t t_ns);
  // The IMU-consistency gate's statistics for a tracked frame (NaN where not computable: the
  // IMU does not cover the span, or the window no longer holds the reference keyframe).
  struct ImuConsistency {
    double rotation_deg = std::numeric_limits<double>::quiet_NaN();       // tracked vs gyro
    double translation_m = std::numeric_limits<double>::quiet_NaN();      // |tracked - predicted|
    double imu_translation_m = std::numeric_limits<double>::quiet_NaN();  // |predicted|
  };
  ImuConsistency TrackedVsImu(size_t reference_index, const FrameOutput& tracked);
  // Angle [deg] between a visual camera rotation a -> b and the gyro's body rotation a -> b
  // seen in camera frames (the three IMU-consistency checks' statistic).
  double VisualVsGyroDeg(const SO3& R_ba_bb_gyro, const SO3& R_ca_cb_visual) const;
  void RefreshScale(size_t index);         // a new tracked keyframe: SystemOptions::scale_refresh_*
  // First frame of the frontend segment of frame `index` within window_s before it (the
  // alignment's and the refresh's frames).
  size_t SegmentWindowStart(size_t index, double window_s) const;
  SE3 ToMetricCamera(const SE3& T_wf_c) const;
  SE3 ToFrontendCamera(const SE3& T_w_c) const;
  std::vector<ImuSample> ImuCovering(int64_t t_from_ns, int64_t t_to_ns) const;
  // The same samples into imu_covering_ (its capacity kept: the per-frame calls allocate
  // nothing); valid until the next call.
  const std::vector<ImuSample>& ImuCoveringScratch(int64_t t_from_ns, int64_t t_to_ns);
  size_t EmittableVio() const;
  void WriteVioSummary(RunSummary* s) const;
  // The final trajectory (SystemOptions::final_trajectory) at Finish.
  struct FinalOutputs {
    std::vector<FinalPoseRecord> poses;     // frames with an online pose, in id order
    std::vector<std::optional<SE3>> T_w_b;  // per frame index: its final body pose
    // vio: one Sim(3) (final frontend camera -> metric camera) per (frontend segment, world
    // segment) with enough frames, and each frame's group (-1, -1: none).
    std::map<std::pair<int, int>, Sim3Fit> fits;
    std::vector<std::pair<int, int>> group;
    int64_t composed = 0, online = 0;  // poses from the final keyframe poses / kept online
  };
  FinalOutputs ComputeFinal(const std::vector<KeyframePose>& keyframe_poses) const;
  void WriteFinalSummary(const FinalOutputs& fin, RunSummary* s) const;
  std::string ProfileTable() const;  // RunSummary::profile

  SystemOptions options_;
  CameraCalibration calibration_;
  std::unique_ptr<CameraModel> source_camera_;
  std::unique_ptr<ImagePreprocessor> preprocessor_;
  std::unique_ptr<VisualOdometry> vo_;
  RunSink* sink_;
  SE3 T_b_c_, T_c_b_;
  std::vector<FrameRecord> records_;  // per frame id: origin and timing until emitted
  size_t emitted_ = 0;
  int64_t frames_with_pose_ = 0;
  std::optional<FrameState> last_state_;  // of the previous frame (log on change)
  double sum_frontend_ms_ = 0.0, sum_preprocess_ms_ = 0.0;
  int64_t dropped_images_ = 0;
  bool finished_ = false;
  // vio
  bool vio_ = false;
  std::vector<ImuSample> imu_;
  std::vector<ImuSample> imu_covering_;  // ImuCoveringScratch's buffer
  std::unique_ptr<SlidingWindowBackend> backend_;
  std::vector<VioFrame> vio_frames_;
  FrontendToWorld map_;  // frontend world -> metric world (Sim(3))
  double backend_ms_in_hook_ = 0.0;
  bool added_this_frame_ = false;
  int64_t current_t_ns_ = 0;
  int64_t last_measured_t_ns_ = 0;  // last frame with a visual measurement in the backend
  int64_t last_attempt_t_ns_ = 0;
  int64_t first_attempt_t_ns_ = 0;
  int alignment_attempts_ = 0;
  std::vector<std::string> alignment_rejections_;
  AlignmentResult alignment_;
  StaticStart static_start_;
  bool static_checked_ = false;
  int64_t aligned_t_ns_ = 0;
  uint64_t aligned_frame_ = 0;
  int imu_only_frames_ = 0, unposed_frames_ = 0, reference_mismatches_ = 0, backend_restarts_ = 0;
  int tracking_gated_ = 0;
  double sum_backend_ms_ = 0.0, sum_init_ms_ = 0.0;
  bool vio_failed_emitted_vo_ = false;
  int64_t last_refresh_t_ns_ = 0;
  int scale_refreshes_ = 0, scale_refreshes_refused_ = 0;
  bool scale_provisional_ = false;  // map_.scale from a re-initialization's baseline, not an alignment
  std::deque<std::pair<double, double>> scale_check_;  // per keyframe interval: backend, visual path [m]
};

}  // namespace dvio
