#include "dvio/frontend/tracking_health.h"

#include <algorithm>
#include <cmath>

namespace dvio {

void TrackingHealthMonitor::Reset() {
  baseline_rmse_.clear();
  reference_rmse_ = 0.0;
  energy_run_ = 0;
  log_scales_.clear();
  first_depth_ = 0.0;
}

void TrackingHealthMonitor::OnTracked(double rmse, double inlier_fraction, int num_active, int max_active,
                                      FrameHealth* h) {
  h->inlier_fraction = inlier_fraction;
  h->active_fraction = max_active > 0 ? static_cast<double>(num_active) / max_active : FrameHealth::kNaN;
  if (reference_rmse_ <= 0.0) {
    if (std::isfinite(rmse) && rmse > 0.0) baseline_rmse_.push_back(rmse);
    if (static_cast<int>(baseline_rmse_.size()) >= std::max(1, options_.baseline_frames)) {
      std::vector<double> v = baseline_rmse_;
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      reference_rmse_ = v[v.size() / 2];
    }
  }
  if (reference_rmse_ > 0.0) {
    h->energy_ratio = rmse / reference_rmse_;
    energy_run_ = h->energy_ratio > options_.max_energy_ratio ? energy_run_ + 1 : 0;
    if (energy_run_ >= std::max(1, options_.energy_persistence)) h->AddFlag("energy");
  }
  if (inlier_fraction < options_.min_inlier_fraction) h->AddFlag("inliers");
  if (h->active_fraction < options_.min_active_fraction) h->AddFlag("starved");
}

void TrackingHealthMonitor::OnKeyframe(double baseline_before, double baseline_after, double median_depth,
                                       FrameHealth* h) {
  // Baselines under 1e-9 (a keyframe taken for rotation or brightness alone) say nothing
  // about scale.
  if (baseline_before > 1e-9 && baseline_after > 1e-9) {
    log_scales_.push_back(std::log(baseline_after / baseline_before));
    while (static_cast<int>(log_scales_.size()) > std::max(1, options_.scale_window_keyframes)) log_scales_.pop_front();
  }
  if (!log_scales_.empty()) {
    double sum = 0.0;
    for (double l : log_scales_) sum += l;
    h->window_scale = sum;
    if (std::abs(sum) > options_.max_window_scale) h->AddFlag("window_scale");
  }
  if (median_depth > 0.0) {
    if (first_depth_ <= 0.0) first_depth_ = median_depth;
    h->depth_ratio = median_depth / first_depth_;
    if (h->depth_ratio > options_.max_depth_ratio || h->depth_ratio < 1.0 / options_.max_depth_ratio) {
      h->AddFlag("depth");
    }
  }
}

}  // namespace dvio
