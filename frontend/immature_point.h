// Immature points: the inverse-depth filter of DSO (TPAMI 2018, sec. IV-D "Candidate Point
// Tracking"; PAPER.md eq. 16-17, after LSD-SLAM's stereo search).
//
// A candidate pixel of a host keyframe keeps an inverse-depth interval [idepth_min,
// idepth_max] (initially [0, inf)). Tracing it on a later frame with known T_frame_host:
//  1. the interval projects to a segment of the epipolar line (clipped to max_search_px
//     when idepth_max is infinite);
//  2. the 8-pixel pattern (rotated by the homography K R K^-1) is compared at 1-pixel steps
//     along the segment (huber energy); quality = second best / best energy, the second
//     best taken outside +-2 steps of the best;
//  3. Gauss-Newton along the line refines the best position to sub-pixel;
//  4. the interval becomes the inverse depths of best +- e, where the pixel error
//     e = 0.2 + 0.2 (a + b) / a grows when the image gradient is perpendicular to the
//     epipolar line (a: squared gradient along it, b: across it; DSO's bound).
// The variance of the estimate is ((idepth_max - idepth_min) / 4)^2 (interval = +-2 sigma).
#pragma once

#include <array>
#include <limits>

#include "dvio/config/options.h"
#include "dvio/camera/camera_model.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/photometric_residual.h"
#include "dvio/graph/se3.h"

namespace dvio {

struct ImmaturePointOptions {
  double max_search_px = 33.0;       // search length when idepth_max = inf (DSO 0.027 (w+h))
  double step_px = 1.0;              // discrete search step (pixels)
  double slack_px = 1.5;             // segment shorter than this: skipped (already precise)
  double min_improvement = 2.0;      // skip unless e * this < segment length (bad condition)
  double huber_threshold = 9.0;      // intensity units
  double outlier_energy = 12.0 * 12.0 * kPatternSize;  // best energy above it: outlier
  int gn_iterations = 3;             // sub-pixel refinement iterations
  int border = 4;                    // pixels; projections nearer the border are out of bounds
  // Activation (ready to become an active point with a depth):
  double min_quality = 3.0;          // second best / best energy
  double max_pixel_interval = 8.0;   // 2 e (pixels)
  double max_relative_interval = 0.4;  // (idepth_max - idepth_min) / idepth
  // The epipolar search's pattern energy (photometric_residual.h SimdMode): auto = the 8
  // pattern pixels as lanes (same bits as off), off = the original loop.
  SimdMode simd = SimdMode::kAuto;

  template <typename V>
  void VisitFields(V& v) {
    v("max_search_px", max_search_px, "px", "search length when idepth_max = inf", opt::Above(0));
    v("step_px", step_px, "px", "discrete search step", opt::Above(0));
    v("slack_px", slack_px, "px", "a segment shorter than this is skipped", opt::Min(0));
    v("min_improvement", min_improvement, "-", "skip unless e * this < segment length", opt::Min(0));
    v("huber_threshold", huber_threshold, "intensity", "", opt::Above(0));
    v("outlier_energy", outlier_energy, "intensity^2", "best energy above it: outlier", opt::Above(0));
    v("gn_iterations", gn_iterations, "iterations", "sub-pixel refinement", opt::Min(0));
    v("border", border, "px", "projections nearer the border are out of bounds", opt::Min(0));
    v("min_quality", min_quality, "-", "activation: second best / best energy", opt::Min(0));
    v("max_pixel_interval", max_pixel_interval, "px", "activation: 2 e", opt::Above(0));
    v("max_relative_interval", max_relative_interval, "-", "activation: (idepth_max - idepth_min) / idepth",
      opt::Above(0));
    v("simd", simd, "", "search energy kernel: auto = pattern pixels as lanes (same bits), off = the original loop",
      opt::Names<SimdMode>{{{"auto", SimdMode::kAuto}, {"off", SimdMode::kOff}}});
  }
};

enum class ImmatureStatus { kUninitialized, kGood, kOutOfBounds, kOutlier, kSkipped, kBadCondition };

// What every trace of one host's points on one frame shares (computed once per host and frame
// instead of per point): the homography K R K^-1 and K t of T_frame_host, the inverse of its
// linear part, the pattern rotated by it, exp(a) and b of frame_host.
struct ImmatureTraceGeometry {
  ImmatureTraceGeometry(const PinholeCamera& camera, const SE3& T_frame_host, const AffineBrightness& frame_host);
  Eigen::Matrix3d KRKi;
  Eigen::Vector3d Kt;
  Eigen::Matrix2d KRKi2_inverse;  // (top-left 2x2 of KRKi)^-1
  std::array<Eigen::Vector2d, kPatternSize> pattern;  // KRKi's 2x2 times the pattern offsets
  double ea = 1.0, b = 0.0;      // exp(a), b
};
const char* ToString(ImmatureStatus status);

class ImmaturePoint {
 public:
  // Host pyramid level 0 and the level-0 pinhole camera; pixel is a level-0 pixel at
  // least kPatternRadius + 1 inside the image.
  ImmaturePoint(const PyramidLevel& host, const Eigen::Vector2d& pixel);

  // One trace on `frame` (level 0). T_frame_host maps host to frame coordinates;
  // frame_host: I_frame ~ exp(a) I_host + b. Updates the interval and returns the status
  // of this trace (also kept in last_status()).
  ImmatureStatus TraceOn(const PyramidLevel& frame, const PinholeCamera& camera,
                         const SE3& T_frame_host, const AffineBrightness& frame_host,
                         const ImmaturePointOptions& options);
  // The same trace with the host-and-frame part computed once (same bits).
  ImmatureStatus TraceOn(const PyramidLevel& frame, const ImmatureTraceGeometry& geometry,
                         const ImmaturePointOptions& options);

  const Eigen::Vector2d& pixel() const { return pixel_; }
  double idepth_min() const { return idepth_min_; }
  double idepth_max() const { return idepth_max_; }
  bool has_upper_bound() const { return std::isfinite(idepth_max_); }
  // Mid-interval estimate (0 while unbounded) and its variance.
  double idepth() const { return has_upper_bound() ? 0.5 * (idepth_min_ + idepth_max_) : 0.0; }
  double idepth_variance() const;
  double quality() const { return quality_; }
  double last_pixel_interval() const { return last_pixel_interval_; }
  ImmatureStatus last_status() const { return last_status_; }
  int num_good_traces() const { return num_good_; }
  // True when the point should be deleted (out of bounds, or an outlier twice in a row).
  bool ShouldDelete() const;
  // Activation criteria (ImmaturePointOptions). The interval test compares the interval
  // width with max_relative_interval * reference_idepth; reference_idepth <= 0 uses the
  // point's own estimate. A common reference (e.g. the window's median inverse depth)
  // avoids a selection bias: with the point's own estimate, points whose estimate came out
  // too near (too large an inverse depth) pass sooner, which shrinks the map's scale.
  bool CanActivate(const ImmaturePointOptions& options, double reference_idepth = 0.0) const;
  // Host pattern intensities (pattern order of kResidualPattern).
  const std::array<float, kPatternSize>& host_intensity() const { return host_intensity_; }

 private:
  Eigen::Vector2d pixel_;
  std::array<float, kPatternSize> host_intensity_;
  Eigen::Matrix2d gradient_outer_;  // sum over the pattern of grad grad^T (host)
  double idepth_min_ = 0.0;
  double idepth_max_ = std::numeric_limits<double>::infinity();
  double quality_ = 0.0;
  double last_pixel_interval_ = std::numeric_limits<double>::infinity();
  ImmatureStatus last_status_ = ImmatureStatus::kUninitialized;
  int num_outliers_in_row_ = 0;
  int num_good_ = 0;
};

}  // namespace dvio
