// DSO's keyframe criterion (TPAMI 2018, sec. IV-C); see keyframe_policy.h.
#include "dvio/frontend/keyframe_policy.h"

#include <algorithm>
#include <cmath>

namespace dvio {

bool NeedKeyframe(const TrackingResult& t, double dt_s, double first_rmse,
                  const KeyframePolicyOptions& o, std::string* reason) {
  if (dt_s < o.min_interval_s) return false;
  const double flow_score = t.flow_translation / o.flow_translation_px + t.flow_full / o.flow_full_px;
  const double gain_score = std::abs(t.brightness.a) / o.max_log_gain;
  if (flow_score + gain_score > 1.0) {
    *reason = gain_score > flow_score ? "brightness" : "flow";
    return true;
  }
  if (first_rmse > 0.0 && t.rmse > o.rmse_factor * first_rmse) {
    *reason = "rmse";
    return true;
  }
  if (dt_s >= o.max_interval_s) {
    *reason = "time";
    return true;
  }
  return false;
}

int DsoLeavingKeyframe(const std::vector<WindowKeyframeInfo>& window, const Eigen::Vector3d& new_center,
                       double min_visible_fraction, bool evict_empty) {
  if (window.size() < 2) return -1;
  const size_t candidates = window.size() - 1;  // not the newest
  for (size_t i = 0; i < candidates; ++i) {
    const WindowKeyframeInfo& h = window[i];
    if (h.num_active == 0 && (h.num_immature > 0 || !evict_empty)) continue;  // candidates not activated yet
    if (h.num_active == 0) return static_cast<int>(i);  // nothing left to hold or activate
    if (h.num_active_visible < min_visible_fraction * static_cast<double>(h.num_active)) return static_cast<int>(i);
  }
  double extent = 0.0;
  for (const WindowKeyframeInfo& k : window) extent = std::max(extent, (k.center - new_center).norm());
  const double eps = 1e-3 * std::max(extent, 1e-9);
  int best = 0;
  double best_score = -1.0;
  for (size_t i = 0; i < candidates; ++i) {
    double sum = 0.0;
    for (size_t j = 0; j < window.size(); ++j) {  // the other window keyframes
      if (j != i) sum += 1.0 / ((window[i].center - window[j].center).norm() + eps);
    }
    const double score = std::sqrt((window[i].center - new_center).norm() + eps) * sum;
    if (score > best_score) {
      best_score = score;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace dvio
