// DSO's keyframe criterion (TPAMI 2018, sec. IV-C); see keyframe_policy.h.
#include "dvio/frontend/keyframe_policy.h"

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

}  // namespace dvio
