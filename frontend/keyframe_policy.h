// Keyframe decision (DSO TPAMI 2018, sec. IV-C "Keyframe Creation"): a new keyframe when
//   flow_t / flow_translation_px + flow_rt / flow_full_px + |a| / max_log_gain > 1
// where flow_t is the RMS optical flow of the reference points under the translation only
// (rotation-compensated: pure rotation creates no parallax for the depth filter), flow_rt
// the flow under the full motion and a the log exposure change against the reference; or
// when the tracking RMSE grew by rmse_factor against the first frame tracked on the
// reference (the scene changed), or when max_interval_s passed.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "dvio/config/options.h"
#include "dvio/frontend/coarse_tracker.h"

namespace dvio {

struct KeyframePolicyOptions {
  double flow_translation_px = 20.0;  // RMS translation-only flow (pixels, level 0)
  double flow_full_px = 60.0;         // RMS full flow (pixels, level 0)
  double max_log_gain = 0.7;          // |a| against the reference (log brightness ratio)
  double rmse_factor = 2.0;           // RMSE / first RMSE after the keyframe
  double max_interval_s = 1.0;        // seconds since the last keyframe
  double min_interval_s = 0.0;        // never sooner (seconds)

  template <typename V>
  void VisitFields(V& v) {
    v("flow_translation_px", flow_translation_px, "px", "RMS translation-only flow (level 0)", opt::Above(0));
    v("flow_full_px", flow_full_px, "px", "RMS full flow (level 0)", opt::Above(0));
    v("max_log_gain", max_log_gain, "-", "|a| against the reference (log brightness ratio)", opt::Above(0));
    v("rmse_factor", rmse_factor, "-", "RMSE / first RMSE after the keyframe", opt::Above(0));
    v("max_interval_s", max_interval_s, "s", "since the last keyframe", opt::Above(0));
    v("min_interval_s", min_interval_s, "s", "never sooner", opt::Min(0));
  }
};

// Returns true with `reason` ("flow", "brightness", "rmse", "time") when a keyframe is due.
bool NeedKeyframe(const TrackingResult& tracking, double seconds_since_keyframe,
                  double first_rmse_on_reference, const KeyframePolicyOptions& options,
                  std::string* reason);

// Which keyframe leaves a full window (DSO TPAMI 2018 sec. IV-C "Keyframe Marginalization"),
// given the window oldest first (the last entry is the newest keyframe, which always stays)
// and the new keyframe's camera centre:
//  1. the oldest keyframe that has neither active nor immature points (it holds a slot for
//     nothing; kept, up to three of six slots stayed empty on long runs) or of which fewer
//     than min_visible_fraction of its active points are in view of the new keyframe (one
//     whose candidates are not activated yet, no active but immature points, is skipped);
//  2. else the largest distance score s(i) = sqrt(d(i, new)) * sum_{j != i} 1 / (d(i, j) + eps)
//     (d: distance between camera centres, eps = 1e-3 x the window's extent: the monocular
//     scale is arbitrary), which keeps the window spread around the newest keyframe.
// Returns the index into `window` (-1 if it has fewer than 2 entries).
struct WindowKeyframeInfo {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // camera centre in the frontend world
  int num_active = 0;
  int num_immature = 0;
  int num_active_visible = 0;  // active points in view of the new keyframe
};
// evict_empty (VisualOdometryOptions::evict_empty_keyframes) false: rule 1 without its "no
// points at all" part (an empty keyframe is skipped like one whose candidates are not
// activated yet: DSO's rule as is).
int DsoLeavingKeyframe(const std::vector<WindowKeyframeInfo>& window, const Eigen::Vector3d& new_center,
                       double min_visible_fraction, bool evict_empty);

}  // namespace dvio
