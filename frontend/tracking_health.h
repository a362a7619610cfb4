// Tracking health: self-checks a run can act on and report (issue 17). A direct frontend
// can drift (above all in scale) while every frame still "tracks"; these measures make such
// a run say so in frames.csv and summary.yaml instead of writing a confident trajectory.
//
// Per tracked frame (the segment's reference statistics restart at every initialization):
//   energy_ratio     the tracker's rmse over the median rmse of the segment's first
//                    baseline_frames tracked frames: the photometric energy relative to the
//                    noise level this segment showed while healthy. Brightness changes the
//                    affine model cannot absorb, motion blur, a scene the map does not
//                    explain raise it.
//   inlier_fraction  the tracker's fraction of residuals below the Huber threshold.
//   active_fraction  active points of the window over max_active_points: a starving map.
// Per keyframe (a new keyframe and the window BA that follows it):
//   window_scale     log of the BA's change of the new keyframe's baseline to its reference
//                    keyframe (|t_new - t_ref| after BA over before), summed over the last
//                    scale_window_keyframes keyframes: how much the photometric window
//                    rescales what the tracker measured — scale consistency between tracker
//                    and window.
//   depth_ratio      median depth of the new keyframe's active points over the same median
//                    of the segment's first keyframe. Monocular scale drift shows here as a
//                    trend the room cannot explain (real depth changes are bounded by the
//                    scene); a coarse check, meant for large drift.
// With an IMU the VIO system adds imu_scale (vio/system.h): the visual translation over the
// last keyframes against the backend's.
// A flag is raised when a measure leaves its bound; `flags` names them ('|'-separated,
// "" = healthy). Bounds were set on clean rendered segments (none flagged), see the
// closing note of issue 17 and docs/DESIGN.md.
#pragma once

#include <deque>
#include <limits>
#include <string>
#include <vector>

#include "dvio/config/options.h"

namespace dvio {

struct TrackingHealthOptions {
  int baseline_frames = 20;            // tracked frames whose median rmse is the segment's noise level [frames]
  double max_energy_ratio = 3.0;       // energy_ratio above this: flag "energy" [-]
  int energy_persistence = 3;          // ... for this many consecutive frames [frames]
  double min_inlier_fraction = 0.5;    // inlier_fraction below this: flag "inliers" [-]
  double min_active_fraction = 0.15;   // active_fraction below this: flag "starved" [-]
  int scale_window_keyframes = 10;     // keyframes summed in window_scale [keyframes]
  double max_window_scale = 0.25;      // |window_scale| above this: flag "window_scale" [log units]
  double max_depth_ratio = 4.0;        // depth_ratio above this or below its inverse: flag "depth" [-]
  // Acting on the scale check (VO only, no IMU: VisualOdometry; 0: off, report only): a
  // keyframe whose |window_scale| exceeds this is a scale collapse: the frame is reported lost
  // ("scale check"), the segment ends and the system re-initializes. Measured (issue 13):
  // healthy runs (ten replay segments, both modes; field tuning segments) reach at most 0.44
  // (MH_02_s80 vo), a moderate field drift (MH_05_s60_field_seed3, 0.23) 0.73, the
  // catastrophic MH_03_s80_field_seed3 (local scale x140, no loss) 1.3-2.2 from 17 s on.
  double loss_window_scale = 1.0;      // [log units]

  template <typename V>
  void VisitFields(V& v) {
    v("baseline_frames", baseline_frames, "frames", "tracked frames whose median rmse is the noise level",
      opt::Min(1));
    v("max_energy_ratio", max_energy_ratio, "-", "energy_ratio above this: flag energy", opt::Above(0));
    v("energy_persistence", energy_persistence, "frames", "... for this many consecutive frames", opt::Min(1));
    v("min_inlier_fraction", min_inlier_fraction, "-", "inlier_fraction below this: flag inliers", opt::Min(0),
      opt::Max(1));
    v("min_active_fraction", min_active_fraction, "-", "active_fraction below this: flag starved", opt::Min(0),
      opt::Max(1));
    v("scale_window_keyframes", scale_window_keyframes, "keyframes", "keyframes summed in window_scale",
      opt::Min(1));
    v("max_window_scale", max_window_scale, "log units", "|window_scale| above this: flag window_scale",
      opt::Above(0));
    v("loss_window_scale", loss_window_scale, "log units",
      "VO: |window_scale| above this at a keyframe: lost (scale check), re-initialize (0: off)", opt::Min(0));
    v("max_depth_ratio", max_depth_ratio, "-", "depth_ratio above this or below its inverse: flag depth",
      opt::Above(1));
  }
};

struct FrameHealth {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double energy_ratio = kNaN;     // NaN before the baseline exists / not tracked
  double inlier_fraction = kNaN;
  double active_fraction = kNaN;
  double window_scale = kNaN;     // at keyframes (NaN otherwise); the running sum
  double depth_ratio = kNaN;      // at keyframes
  double imu_scale = kNaN;        // vio only (set by the system)
  double imu_rotation_deg = kNaN; // vio only: tracked vs gyro rotation [deg] (vio/system.h's gate)
  double imu_translation_m = kNaN; // vio only: tracked vs IMU-predicted translation [m]
  std::string flags;              // "" healthy; else e.g. "energy|window_scale"
  void AddFlag(const std::string& f) { flags += (flags.empty() ? "" : "|") + f; }
};

// The per-segment state behind FrameHealth (VisualOdometry owns one).
class TrackingHealthMonitor {
 public:
  explicit TrackingHealthMonitor(const TrackingHealthOptions& options = {}) : options_(options) {}
  // A new segment (initialization): forget the baseline and the keyframe history.
  void Reset();
  // A tracked frame: fills energy, inliers, active fraction and their flags into `h`.
  void OnTracked(double rmse, double inlier_fraction, int num_active, int max_active, FrameHealth* h);
  // A new keyframe after its BA: baseline to the reference keyframe before and after the BA
  // (same units), the median active-point depth of the new keyframe (<= 0: unknown).
  void OnKeyframe(double baseline_before, double baseline_after, double median_depth, FrameHealth* h);
  const TrackingHealthOptions& options() const { return options_; }

 private:
  TrackingHealthOptions options_;
  std::vector<double> baseline_rmse_;
  double reference_rmse_ = 0.0;
  int energy_run_ = 0;
  std::deque<double> log_scales_;
  double first_depth_ = 0.0;
};

}  // namespace dvio
