// Monocular direct visual odometry (DSO's front end with its windowed photometric BA,
// without the marginalization prior; PAPER.md eq. 12-13 and 16-17), single-threaded and
// deterministic by default ("Mapping thread" below: the real-time mode):
//
//   frame -> pyramid -> [initializing] MonocularInitializer until parallax
//                       [tracking]     CoarseTracker against the newest keyframe (start:
//                                      IMU prediction if given, else constant velocity,
//                                      then zero motion as a second try)
//         -> trace the immature points of every window keyframe (depth filter)
//         -> KeyframePolicy -> new keyframe: activate converged immature points (budget:
//            active points the new keyframe sees), select new candidates, drop one
//            keyframe from a full window (DSO's rule, see dso_keyframe_dropping; its
//            points go to the map), run the windowed photometric BA (photometric_ba.h: poses, brightness
//            and inverse depths of the window; or, with ba.enabled false, a 1-D Gauss-Newton
//            refinement of each point's inverse depth on the new keyframe fused with its
//            variance), and project all active points into the new keyframe as the
//            tracker's reference. The new keyframe's frame reports the BA's pose; earlier
//            frames keep the pose they were tracked with (online output).
//            With ba.marginalize (default) the leaving keyframe is marginalized into the
//            window's prior before the new keyframe's points are activated (at the window's
//            state after the last BA; photometric_ba.h MarginalizePhotometricKeyframe): its
//            points with enough residuals and the points the new keyframe does not see are
//            marginalized (to the map), the others dropped; the prior and the keyframes'
//            first-estimate linearization points are cleared at a reset. Without it the
//            oldest keyframe is held fixed and a leaving keyframe's information is lost.
//
// Mapping thread (options.mapping_thread, `dvio run --realtime`; DSO's real-time design):
// the calling thread only builds the pyramid, tracks, decides keyframes and returns; a
// mapping thread consumes the tracked frames from a queue: tracing of the window's immature
// points on every frame, and for a keyframe: activation, marginalization, pixel selection,
// the window BA and the next tracking reference. The tracker keeps tracking against the
// last finished keyframe (its own copy of the reference) until the mapping thread publishes
// the new one; frames tracked meanwhile report their motion relative to the pending
// keyframe (the old reference's tracking composed with the pending keyframe's tracked pose,
// same information: FrameOutput::reference_frame is the newest keyframe decided, so the
// VIO backend's reference keyframe stays the frontend's). No second keyframe is decided
// while one is pending; non-keyframe frames beyond mapping_queue_frames waiting are not
// traced (counted). A keyframe's frame reports its tracked pose (the BA's comes later).
// Not deterministic (thread timing); the default (false) is the single-threaded,
// bit-for-bit repeatable order above. A tracking loss waits for the mapping thread to
// finish before re-initializing. Accessors of the map (MapPoints, KeyframePoses, counts)
// need Flush() first.
//
// Tracking loss (the tracker fails from both starts: black or frozen frame, jump; or, VO
// only, the scale check: health.loss_window_scale) is reported per frame; the system re-initializes from the next frames, anchoring the new
// segment at the last good pose (monocular scale of the new segment is arbitrary; it is
// set so that the new median depth equals the old keyframe's).
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/frontend/coarse_tracker.h"
#include "dvio/frontend/immature_point.h"
#include "dvio/frontend/keyframe_policy.h"
#include "dvio/frontend/monocular_initializer.h"
#include "dvio/frontend/photometric_ba.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/frontend/tracking_health.h"

namespace dvio {

struct VisualOdometryOptions {
  int pyramid_levels = 5;            // levels built per frame
  int window_keyframes = 6;          // keyframes whose points stay active
  int candidates_per_keyframe = 1500;  // immature points selected per keyframe
  int max_active_points = 2500;      // active points over the window
  double refine_photometric_sigma = 6.0;  // intensity noise in the depth refinement
  double refine_outlier_energy = 2.0 * 9.0 * 9.0;  // per-pixel energy: drop the point
  int min_reference_points = 150;    // fewer projected points: tracking is declared lost
  // With an external (IMU) prediction the tracker starts at this pyramid level instead of
  // the coarsest (-1: the coarsest, as without one): the coarse levels exist to pull a poor
  // start into the fine levels' basin, a good prediction is in it already, and each level
  // costs about the same (the coarse levels keep ~20-90 % of the points). Only on a
  // reference that has tracked a frame: a result that is not ok or whose RMSE exceeds
  // predicted_recheck_rmse x the reference's first RMSE is tracked again over all levels
  // from the prediction (the better one kept). Measured (vio, V1_01_s35, MH_01_s47.5,
  // V1_02_s40): tracking stage -40 %, ATE unchanged to 0.1 mm (docs/DESIGN.md).
  int predicted_coarsest_level = 1;  // [level]
  double predicted_recheck_rmse = 1.5;  // [-]
  // Finer starts. A track from the coarsest level (no prediction, or the first frame on a
  // reference) is suspect when it is not ok, its RMSE exceeds finer_track_rmse_ratio x the
  // previous tracked frame's, it rotates more than finer_track_max_rotation_deg away from
  // the constant-velocity (or predicted) guess, or its gain a moves more than
  // finer_track_max_gain_step from the guess's (the previous frame's). A suspect track is
  // tracked again from the same guess starting 1, ..., finer_track_levels levels below the
  // coarsest, and the best result is kept (BetterTrack: ok first, then plausible = within
  // both bounds, then the lower RMSE). The coarsest level (47 x 30 px at 752 x 480) has
  // minima of its own: on the field renders a frame's all-level track converged 5-20 deg off
  // the truth, often at a "flattened" gain (a -0.7 .. -2.4, b +10 .. +22: the points moved
  // onto the dark flat background, e^a scaling the reference's contrast away), sometimes
  // at a lower RMSE than the true pose, where the track from one or two levels finer found
  // the true pose (0.02-0.1 deg); docs/DESIGN.md "Frontend", coarsest-level minima.
  // finer_track_levels 0: off.
  int finer_track_levels = 2;              // [levels]
  double finer_track_rmse_ratio = 1.5;     // [-] x the previous tracked frame's RMSE
  double finer_track_max_rotation_deg = 1.5;  // [deg] from the guess
  double finer_track_max_gain_step = 0.3;  // [log gain] |a - a of the guess|
  // At a successful initialization the frames the initializer held (between its first frame
  // and the new keyframe) are tracked again against the new keyframe's reference, from the
  // initializer's pose, like any later frame: their pose becomes reference x tracking and
  // FrameOutput::reference_frame / tracking are set (a track that is not ok keeps the
  // initializer's pose). The initializer estimated each held frame once, with the inverse
  // depths of that moment (small parallax, far from final): measured on the ten replay
  // segments (vo, final keyframe poses) those frames were 6-79 mm rms off where the frames
  // after the second keyframe were 1.2-6.4 mm, and they were most of the non-keyframe error.
  // At most retrack_max_frames of them (the newest; their level-0 images, 1.2 MB each at
  // 640x480, are kept while the initializer runs and their pyramids rebuilt at success)
  // [frames]; 0: off (the initializer's poses as they are).
  int retrack_max_frames = 40;
  double starved_interval_factor = 2.5;  // with < max_active_points / 2 active points,
                                         // immature.max_relative_interval is multiplied by it
  // Activation interval test relative to the window's median inverse depth (true) or to
  // each candidate's own estimate (false: biased towards points estimated too near).
  bool activation_reference_median = true;
  // Which keyframe leaves a full window: DSO's rule (true: the newest stays; the oldest with
  // under min_visible_fraction of its active points in view of the new keyframe, else the
  // one with the largest DSO distance score) or the oldest (false).
  bool dso_keyframe_dropping = true;
  double min_visible_fraction = 0.05;  // fraction of a keyframe's active points (0..1)
  // With DSO's rule: a keyframe with neither active nor immature points leaves first (kept,
  // it holds a window slot for nothing: up to 3 of 6 slots on full-length replays, active
  // points 2400 -> 1500, V2_01's loss after landing). Off by default: on the held-out field
  // segments of issue 13 it turned MH_03_s40_field_seed2 into a catastrophic scale drift
  // (local scale 1.4 .. 7143, no loss reported) and MH_05_s30_field's into 3.9 (0.54 without);
  // docs/DESIGN.md "Frontend".
  bool evict_empty_keyframes = false;
  // Jump frames (issue 13, VO only: no external prediction and no tracked-pose hook). A
  // track whose RMSE exceeds jump_rmse_ratio x the previous tracked frame's RMSE (DSO's
  // re-track test, setting_reTrackThreshold 1.5) and whose rotation is more than
  // jump_rotation_deg from the constant-velocity guess is taken as a wrong track accepted as
  // ok: the frame keeps its tracked pose in the output (flag "jump") but never becomes a
  // keyframe, is not traced into the immature points, and the motion model continues from
  // the guess. At most jump_max_frames frames in a row (a real rotation step is then
  // accepted). Set on tuning data (docs/DESIGN.md "Frontend", jump frames): the wrong track
  // of MH_03_s80_field_seed3 at 9.75 s (est 2.80 deg, true 0.38: 2.90 deg from the guess, RMSE
  // x1.48) is caught; correct tracks with RMSE ratio > 1.4 deviate at most 2.07 deg (a true
  // rotation jerk, V2_02_s50_field_seed3 6.30 s) and at most 1.25 deg on the ten replay
  // segments, where the rule never fires (trajectories bit-identical). 0 (either): off, the
  // default: with 1.4 / 2.5 the tuning MH_03_s80_field_seed3 changed from local-scale drift
  // 1.54 / 0.16 (two segments, the scale check below) to 1.00 / 0.29, and the held-out
  // MH_05_s30_field from 0.54 / 0.40 to 17.6 (it caught the known wrong track at 3.10 s, and
  // two more at 5.6-5.75 s, but the run drifted anyway); docs/DESIGN.md.
  double jump_rmse_ratio = 0.0;     // [-] x the previous frame's RMSE (tested: 1.4)
  double jump_rotation_deg = 0.0;   // [deg] from the constant-velocity guess (tested: 2.5)
  int jump_max_frames = 1;          // [frames] in a row
  // Keyframes, BA, marginalization and immature tracing on a mapping thread (real-time mode,
  // see the header comment; not deterministic). Meant for input at its real rate (`dvio run
  // --realtime`, a live camera): fed faster, the tracker outruns the mapping thread and the
  // map starves. false: one thread, bit-for-bit repeatable.
  bool mapping_thread = false;
  // Mapping thread: non-keyframe frames waiting for tracing beyond this are dropped from the
  // queue (oldest first; keyframes are never dropped) [frames].
  int mapping_queue_frames = 2;
  PixelSelectorOptions selector;
  CoarseTrackerOptions tracker;
  ImmaturePointOptions immature;
  MonocularInitializerOptions initializer;
  KeyframePolicyOptions keyframes;
  PhotometricBAOptions ba;  // windowed photometric BA at every new keyframe
  TrackingHealthOptions health;  // self-checks per frame (frontend/tracking_health.h)

  // The field list (config/options.h): this struct's own fields under `vo:`, each member
  // struct as its own section. YAML: frontend/vo_options_yaml.h.
  template <typename V>
  void VisitFields(V& v) {
    v.Group("vo", "the odometry's own options", [&](auto& g) {
      g("pyramid_levels", pyramid_levels, "levels", "levels built per frame", opt::Min(1));
      g("window_keyframes", window_keyframes, "keyframes", "keyframes whose points stay active", opt::Min(2));
      g("candidates_per_keyframe", candidates_per_keyframe, "points", "immature points selected per keyframe",
        opt::Min(0));
      g("max_active_points", max_active_points, "points", "active points over the window", opt::Min(1));
      g("refine_photometric_sigma", refine_photometric_sigma, "intensity", "noise in the depth refinement",
        opt::Above(0));
      g("refine_outlier_energy", refine_outlier_energy, "intensity^2", "per-pixel energy: drop the point",
        opt::Above(0));
      g("min_reference_points", min_reference_points, "points", "fewer projected points: tracking lost",
        opt::Min(0));
      g("predicted_coarsest_level", predicted_coarsest_level, "level",
        "with an IMU prediction the tracker starts at this level (-1: the coarsest)", opt::Min(-1));
      g("predicted_recheck_rmse", predicted_recheck_rmse, "-",
        "a predicted track above this x the reference's first RMSE is redone over all levels", opt::Above(0));
      g("finer_track_levels", finer_track_levels, "levels",
        "a suspect all-level track is redone from 1..this levels below the coarsest, the best kept (0: off)",
        opt::Min(0));
      g("finer_track_rmse_ratio", finer_track_rmse_ratio, "-",
        "finer starts: an RMSE above this x the previous tracked frame's is suspect", opt::Above(0));
      g("finer_track_max_rotation_deg", finer_track_max_rotation_deg, "deg",
        "finer starts: a rotation from the guess above this is suspect and ranks below", opt::Above(0));
      g("finer_track_max_gain_step", finer_track_max_gain_step, "log gain",
        "finer starts: a gain step from the guess's above this is suspect and ranks below", opt::Above(0));
      g("retrack_max_frames", retrack_max_frames, "frames",
        "the initializer's held frames tracked again on the new map at success (newest first kept), 0: off",
        opt::Min(0));
      g("starved_interval_factor", starved_interval_factor, "-",
        "with < max_active_points / 2 active, max_relative_interval x this", opt::Above(0));
      g("activation_reference_median", activation_reference_median, "",
        "activation interval relative to the window's median inverse depth (false: the candidate's)");
      g("dso_keyframe_dropping", dso_keyframe_dropping, "", "DSO's rule for the keyframe that leaves (false: oldest)");
      g("evict_empty_keyframes", evict_empty_keyframes, "",
        "with DSO's rule, a keyframe without active and immature points leaves first");
      g("jump_rmse_ratio", jump_rmse_ratio, "-",
        "jump frame: RMSE above this x the previous frame's (and the rotation test; 0: off)", opt::Min(0));
      g("jump_rotation_deg", jump_rotation_deg, "deg",
        "jump frame: rotation from the constant-velocity guess above this (0: off)", opt::Min(0));
      g("jump_max_frames", jump_max_frames, "frames", "jump frames in a row at most (then accepted)", opt::Min(1));
      g("min_visible_fraction", min_visible_fraction, "-", "of a keyframe's active points in view", opt::Min(0),
        opt::Max(1));
      g("mapping_thread", mapping_thread, "",
        "keyframes, BA, marginalization, tracing on a mapping thread (real-time; not deterministic)");
      g("mapping_queue_frames", mapping_queue_frames, "frames",
        "mapping thread: waiting non-keyframe frames beyond this are not traced", opt::Min(0));
    });
    v.Section("selector", selector, "pixel selection (frontend/pixel_selector.h)");
    v.Section("tracker", tracker, "coarse-to-fine direct alignment (frontend/coarse_tracker.h)");
    v.Section("immature", immature, "inverse-depth point filter (frontend/immature_point.h)");
    v.Section("initializer", initializer, "monocular initializer (frontend/monocular_initializer.h)");
    v.Section("keyframes", keyframes, "keyframe policy (frontend/keyframe_policy.h)");
    v.Section("ba", ba, "windowed photometric BA (frontend/photometric_ba.h)");
    v.Section("health", health, "tracking self-checks (frontend/tracking_health.h)");
  }
};

// Wall time of the frontend's stages [ms] (timing.csv columns, the run's profile.md). Per
// frame: what ran on the calling thread for that frame; with the mapping thread the
// keyframe stages (and tracing) run there and are only in VisualOdometry::StageTotals().
struct FrontendStageTimes {
  double pyramid_ms = 0.0;            // image pyramid of the frame
  double initializer_ms = 0.0;        // monocular initializer (first frame, parallax test, poses)
  double tracking_ms = 0.0;           // coarse-to-fine tracking (both starts), frozen-frame check
  double trace_ms = 0.0;              // immature points traced on the frame (depth filter)
  double keyframe_decision_ms = 0.0;  // KeyframePolicy
  double activation_ms = 0.0;         // new keyframe: visibility, leaving keyframe, activation
  double marginalization_ms = 0.0;    // new keyframe: the leaving keyframe into the prior
  double selection_ms = 0.0;          // new keyframe: pixel selection, new immature points
  double ba_ms = 0.0;                 // new keyframe: windowed photometric BA (or depth refinement)
  double reference_ms = 0.0;          // new keyframe: projecting the window into the tracker's reference

  void Add(const FrontendStageTimes& o);
  double Sum() const;
  // Stage i (0 <= i < kNumStages) in the order below: its timing.csv column name (a static
  // string) and its time, for callers that must not build Named()'s vector per frame.
  static constexpr int kNumStages = 10;
  static const char* Column(int i);
  double Ms(int i) const;
  // ("pyramid_ms", pyramid_ms), ... in the order above (timing.csv column names).
  std::vector<std::pair<std::string, double>> Named() const;
  // The same with profile.md's labels ("pyramid", ..., "window BA", "tracker reference").
  std::vector<std::pair<std::string, double>> Labelled() const;
};

// What the frontend did with a frame (frames.csv and log.txt spell them ToString's way).
enum class FrameState {
  kInitializing,  // held by the monocular initializer (gets a pose if it succeeds)
  kInitialized,   // the initializer succeeded on this frame (first keyframe pair)
  kTracked,       // tracked against the newest keyframe
  kLost,          // the tracker failed (or a frozen frame): no pose, re-initialization starts
};
// "initializing", "initialized", "tracked", "lost".
const char* ToString(FrameState state);

// Finer starts (VisualOdometryOptions::finer_track_*). Whether track r of a frame against
// the reference at T_w_ref stays within the bounds around the guess it started from: its
// rotation within max_rotation_deg of T_w_guess's and its gain a within max_gain_step of
// a_guess (the relative gain it started from).
bool PlausibleTrack(const TrackingResult& r, const SE3& T_w_ref, const SE3& T_w_guess, double a_guess,
                    double max_rotation_deg, double max_gain_step);
// Whether track a ranks above track b: ok first, then plausible, then the lower RMSE.
bool BetterTrack(const TrackingResult& a, bool a_plausible, const TrackingResult& b, bool b_plausible);

struct FrameOutput {
  int64_t t_ns = 0;
  bool has_pose = false;
  SE3 T_w_c;
  bool is_keyframe = false;
  FrameState state = FrameState::kInitializing;
  std::string detail;  // initializer message, keyframe reason, loss cause
  TrackingResult tracking;  // valid when state is kTracked or kLost
  int num_active = 0;       // active points over the window after this frame (count)
  int num_immature = 0;     // immature points over the window after this frame (count)
  int num_reference = 0;    // points projected into the tracking reference (count)
  // frames() index of the keyframe this frame was tracked against (tracked/lost), else -1.
  int reference_frame = -1;
  // Trajectory segment of this pose (valid if has_pose): 0 for the first initialization,
  // +1 per re-initialization after a loss. A monocular segment has its own scale (and,
  // without an external anchor, its own gauge), so poses of different segments must not
  // be aligned as one trajectory (`dvio eval --per-segment`).
  int segment = -1;
  FrameHealth health;  // tracked frames (and keyframes' scale checks); flags "" = healthy
  FrontendStageTimes timing;  // this frame's stages on the calling thread
};

struct MapPoint {
  Eigen::Vector3d p_w;
  float intensity = 0.f;
  int host_keyframe = 0;   // KeyframePose::id of its host
  double depth = 0.0;      // camera z in the host (1 / inverse depth), final
};

// A keyframe's final pose: the window's estimate after the last BA while it is in the
// window, frozen when it leaves (marginalized or dropped, or at a reset).
struct KeyframePose {
  int id = 0;          // 0, 1, ... in creation order
  size_t frame = 0;    // frames() index of its frame
  int64_t t_ns = 0;
  SE3 T_w_c;
  bool in_window = false;  // still in the window (its pose may still change)
};

class VisualOdometry {
 public:
  // Called once per successfully tracked frame (state kTracked, has_pose, tracking and
  // reference_frame filled, pose = the tracker's), before that pose is used for depth
  // tracing, the keyframe decision and a new keyframe: a returned pose replaces it (also in
  // frames()). The VIO system returns the backend's pose here, so frames and new keyframes
  // enter the photometric window at the IMU-fused pose. The hook must not call AddFrame.
  using TrackedPoseHook = std::function<std::optional<SE3>(size_t frame_index, const FrameOutput& tracked)>;

  VisualOdometry(const PinholeCamera& camera, const VisualOdometryOptions& options = {});
  ~VisualOdometry();  // stops the mapping thread (its queue is processed first)
  VisualOdometry(const VisualOdometry&) = delete;
  VisualOdometry& operator=(const VisualOdometry&) = delete;

  void SetTrackedPoseHook(TrackedPoseHook hook) { tracked_pose_hook_ = std::move(hook); }
  // frames() index of the keyframe the next frame is tracked against (the newest), or -1.
  // With the mapping thread: the newest keyframe decided (it may still be pending).
  int reference_frame() const {
    if (!tracking_) return -1;
    return static_cast<int>(keyframe_pending_ ? pending_frame_ : ref_.frame);
  }
  // Mapping thread: waits until it has processed every queued frame (no-op without it).
  // Call before the map accessors below and at the end of the input.
  void Flush();
  // Sum of every frame's stages so far, both threads (call Flush() first for a final sum).
  FrontendStageTimes StageTotals() const;
  // Mapping thread: non-keyframe frames not traced because the queue was full (count).
  int num_skipped_traces() const;

  // Processes one undistorted, photometrically corrected frame (CV_8UC1 or CV_32FC1, the
  // camera's size). T_w_c_prediction: an external (IMU) prediction of this frame's pose.
  // Frames consumed by the initializer get their poses when it succeeds: read frames()
  // for the final per-frame result.
  FrameOutput AddFrame(int64_t t_ns, const cv::Mat& image,
                       const std::optional<SE3>& T_w_c_prediction = std::nullopt);

  // Drops the current segment (its keyframes and points retire into the map as at a loss)
  // and re-initializes from the next frame. For a caller that found the segment wrong, e.g.
  // the VIO system when an initialization disagrees with the gyro (vio/system.h).
  void Reinitialize();

  const std::vector<FrameOutput>& frames() const { return frames_; }
  // Frames before this index are final (their pose will not change); frames held by the
  // initializer may still get a pose.
  size_t first_unsettled_frame() const { return init_frames_.empty() ? frames_.size() : init_frames_.front(); }
  // Active points of the window plus all points of keyframes that left it (their depth and
  // host pose when they left: marginalized, or with the keyframe at a reset).
  std::vector<MapPoint> MapPoints() const;
  // Every keyframe so far, ordered by id, with its final pose (see KeyframePose).
  std::vector<KeyframePose> KeyframePoses() const;
  int num_keyframes() const { return num_keyframes_; }
  // Ids of the window's keyframes, oldest first (diagnostics).
  std::vector<int> window_keyframe_ids() const {
    std::vector<int> ids;
    for (const Keyframe& kf : window_) ids.push_back(kf.id);
    return ids;
  }
  int num_losses() const { return num_losses_; }
  int num_rejected_initializations() const { return num_rejected_initializations_; }  // Reinitialize()
  // Predicted tracks from predicted_coarsest_level redone over all levels.
  int num_full_retracks() const { return num_full_retracks_; }
  // Suspect tracks redone from finer levels (VisualOdometryOptions::finer_track_levels), and
  // how many of them a finer start replaced.
  int num_finer_tracks() const { return num_finer_tracks_; }
  int num_finer_tracks_kept() const { return num_finer_tracks_kept_; }
  // Held initializer frames tracked again at initializations (retrack_max_frames).
  int num_retracked_initializer_frames() const { return num_retracked_; }
  // Frames taken as jumps (VisualOdometryOptions::jump_rmse_ratio): not keyframes, not traced.
  int num_jump_frames() const { return num_jump_frames_; }
  // Losses declared by the scale check (TrackingHealthOptions::loss_window_scale).
  int num_scale_losses() const { return num_scale_losses_; }
  int num_marginalized_points() const { return num_marginalized_points_; }
  // Marginalizations whose information was not finite: the prior was dropped (the window
  // forgot) instead of carrying NaN (PhotometricMarginalization::non_finite).
  int num_prior_resets() const { return num_prior_resets_; }
  int num_dropped_points() const { return num_dropped_points_; }
  // The window's marginalization prior (nullptr: none yet, or marginalization off).
  const MarginalPriorFactor* prior() const { return prior_.get(); }
  int num_initializations() const { return num_initializations_; }
  bool initialized() const { return tracking_; }
  const PinholeCamera& camera() const { return camera_; }
  const VisualOdometryOptions& options() const { return options_; }

 private:
  struct ActivePoint {
    Eigen::Vector2d pixel;  // in the host keyframe (level 0)
    double idepth = 0.0;
    double variance = 0.0;
    float intensity = 0.f;
  };
  struct Keyframe {
    int id = 0;
    size_t frame = 0;  // frames() index of its frame
    int64_t t_ns = 0;
    ImagePyramid pyramid;
    SE3 T_w_c;
    AffineBrightness brightness;  // absolute: I_kf ~ exp(a) I_first + b
    bool has_lin = false;         // first-estimate linearization point (in the prior)
    SE3 lin_T_w_c;
    AffineBrightness lin_brightness;
    std::vector<ImmaturePoint> immature;
    std::vector<ActivePoint> active;
  };

  // The tracker's reference keyframe as the calling thread sees it (a snapshot: with the
  // mapping thread the window moves on meanwhile).
  struct TrackingReference {
    int id = -1;
    size_t frame = 0;
    int64_t t_ns = 0;
    SE3 T_w_c;
    AffineBrightness brightness;
  };
  struct PendingKeyframeHealth {
    bool valid = false;
    double baseline_before = 0.0, baseline_after = 0.0, median_depth = 0.0;
  };
  // A tracked frame for the mapping thread.
  struct MappingJob {
    ImagePyramid pyramid;
    size_t frame = 0;
    int64_t t_ns = 0;
    SE3 T_w_c;            // as tracked (the tracker's world: its reference's pose then)
    AffineBrightness ab;  // absolute brightness of the frame, as tracked
    // The same relative to the reference it was tracked against: the mapping thread applies
    // them to that keyframe's current pose and brightness (a BA since may have moved it).
    int ref_id = -1;
    SE3 T_ref_c;
    AffineBrightness ab_rel;
    bool keyframe = false;
    double baseline_before = 0.0;  // keyframe: its distance to that reference as tracked
  };
  // A finished keyframe: the tracker's new reference.
  struct PublishedReference {
    CoarseTracker tracker;
    TrackingReference ref;
    SE3 T_w_c_entered;  // the keyframe's pose when it was decided (before the BA)
    PendingKeyframeHealth health;
  };

  void HandleInitialization(const ImagePyramid& pyramid, size_t frame_index, FrontendStageTimes* times);
  // At success, after the new keyframe's reference is installed: init_images_' frames
  // tracked against it (VisualOdometryOptions::retrack_max_frames); T_w_k follows.
  void RetrackInitializerFrames(std::vector<SE3>* T_w_k, FrontendStageTimes* times);
  void TrackFrame(ImagePyramid& pyramid, size_t frame_index, const std::optional<SE3>& prediction,
                  FrontendStageTimes* times);
  void TraceImmature(const ImagePyramid& pyramid, const SE3& T_w_c, const AffineBrightness& ab);
  void MakeKeyframe(const ImagePyramid& pyramid, int64_t t_ns, const SE3& T_w_c, const AffineBrightness& ab,
                    std::vector<ActivePoint> initial_points, size_t frame, FrontendStageTimes* times);
  // The health data of a new keyframe (window_.back()) tracked against keyframe ref_id.
  PendingKeyframeHealth KeyframeHealth(int ref_id, double baseline_before) const;
  TrackingReference NewestReference() const;
  // Calling thread: the newest keyframe becomes the tracker's reference now.
  void InstallNewestReference(FrontendStageTimes* times);
  // Calling thread, mapping mode: adopts a reference the mapping thread published.
  void AdoptPublishedReference();
  void Enqueue(MappingJob job);
  void MappingLoop();
  // Mapping thread: one queued frame (trace; keyframe: MakeKeyframe and the new reference).
  std::optional<PublishedReference> ProcessMappingJob(const MappingJob& job, FrontendStageTimes* times);
  void WaitMappingIdle();
  void CountWindowPoints(int* active, int* immature) const;
  void RefineActivePoints(Keyframe* host, const Keyframe& target);
  void BundleAdjustWindow();
  void AdoptNewestKeyframePose(FrameOutput* out);
  // Active points of each window keyframe that project into a keyframe at T_w_new.
  std::vector<int> VisibleActivePoints(const SE3& T_w_new) const;
  // Index into window_ of the keyframe that leaves when one at T_w_new joins (-1: none).
  int LeavingKeyframe(const SE3& T_w_new, const std::vector<int>& visible) const;
  Eigen::Vector3d PointInHost(const ActivePoint& p) const;  // host camera frame
  void SetTrackerReference(CoarseTracker* tracker) const;
  std::vector<PhotometricBAKeyframe> WindowKeyframesForBA() const;
  std::vector<PhotometricBAPoint> WindowPointsForBA() const;
  // Marginalizes (ba.marginalize) and retires window_[index]; T_w_new: the incoming
  // keyframe (its view decides which other points leave), if any.
  void RemoveKeyframe(size_t index, const std::optional<SE3>& T_w_new);
  void StartReinitialization();
  void Retire(const Keyframe& kf);
  size_t NumWindowActivePoints() const;  // over the window (a reserve bound)

  PinholeCamera camera_;
  VisualOdometryOptions options_;
  TrackedPoseHook tracked_pose_hook_;
  PixelSelector selector_;
  CoarseTracker tracker_;
  MonocularInitializer initializer_;
  bool tracking_ = false;
  std::vector<size_t> init_frames_;  // frames waiting for the initializer's poses
  // The newest held frames' level-0 intensities (retrack_max_frames), frames() index first:
  // their pyramids are rebuilt from them at success (a fourth of a pyramid's memory; the same
  // pyramid, bit for bit).
  std::deque<std::pair<size_t, cv::Mat>> init_images_;
  SE3 T_w_origin_;                   // world pose of the next initializer's frame 0
  double origin_median_depth_ = 0.0; // scale hint for re-initialization (0: free)
  std::deque<Keyframe> window_;
  int next_keyframe_id_ = 0;
  double first_rmse_on_reference_ = 0.0;
  AffineBrightness last_brightness_rel_;  // last frame vs the newest keyframe
  std::vector<FrameOutput> frames_;
  struct RetiredPoint {
    int host = 0;  // keyframe id
    ActivePoint point;
  };
  std::vector<RetiredPoint> retired_points_;  // world position from the host's final pose
  std::vector<KeyframePose> retired_keyframes_;
  std::shared_ptr<MarginalPriorFactor> prior_;
  int num_marginalized_points_ = 0, num_dropped_points_ = 0;
  int num_prior_resets_ = 0;
  int num_keyframes_ = 0, num_losses_ = 0, num_initializations_ = 0, num_rejected_initializations_ = 0;
  int num_full_retracks_ = 0;
  int num_finer_tracks_ = 0;
  int num_finer_tracks_kept_ = 0;
  int num_retracked_ = 0;
  int num_jump_frames_ = 0;
  int num_scale_losses_ = 0;
  int consecutive_jumps_ = 0;
  double last_rmse_ = 0.0;  // the previous tracked frame's RMSE (0: none in this segment)
  SE3 T_w_last_, T_w_prev_;
  int64_t t_last_ns_ = 0, t_prev_ns_ = 0;  // their frames' times (constant-velocity model)
  bool have_prev_ = false;
  cv::Mat last_coarse_;  // level-2 image of the last frame (frozen-frame detection)
  // Kept storage of the per-frame work (issue 14: no allocation per frame once grown): the
  // frame's pyramid (rebuilt in place; a keyframe copies it into spare_pyramid_'s storage,
  // which a leaving keyframe's pyramid refills), the build's scratch, the tracker's
  // workspace and the frozen-frame check's coarse image (swapped with last_coarse_).
  ImagePyramid frame_pyramid_;
  ImagePyramid::BuildScratch pyramid_scratch_;
  ImagePyramid spare_pyramid_;
  CoarseTracker::TrackWorkspace track_workspace_;
  cv::Mat coarse_;
  // MakeKeyframe's activation buffers (the thread that runs MakeKeyframe only).
  std::vector<ImmaturePoint> immature_keep_scratch_;
  std::vector<const ImmaturePoint*> immature_ready_scratch_;
  TrackingHealthMonitor health_;
  PendingKeyframeHealth pending_health_;  // set by TrackFrame at a new keyframe
  TrackingReference ref_;                 // the tracker_'s reference keyframe
  FrontendStageTimes caller_totals_;      // stages on the calling thread
  // Calling thread, mapping mode: a keyframe decided but not yet published.
  bool keyframe_pending_ = false;
  size_t pending_frame_ = 0;
  SE3 pending_T_w_c_;
  // Mapping thread state (guarded by mutex_); window_ and the map belong to the mapping
  // thread while it is busy or jobs are queued.
  mutable std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<MappingJob> jobs_;
  bool mapping_busy_ = false, stop_ = false;
  std::optional<PublishedReference> published_;
  FrontendStageTimes mapping_totals_;
  int mapped_active_ = 0, mapped_immature_ = 0;  // window counts after the last job
  int num_skipped_traces_ = 0;
  // An exception on the mapping thread: the queue is dropped and the next AddFrame or Flush
  // rethrows it on the calling thread (as the offline mode would have thrown it).
  std::exception_ptr mapping_error_;
  std::thread mapper_;  // last: started after everything above is constructed
};

}  // namespace dvio
