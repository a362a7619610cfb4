// Monocular initialization by two-view direct alignment with per-point inverse depths
// (after DSO's CoarseInitializer, TPAMI 2018 sec. IV-D / code "CoarseInitializer"):
// frame 0's candidate points start at inverse depth 1 and each later frame is aligned to
// frame 0 by Levenberg-Marquardt over [T_cur_first (6, frontend left tangent), a, b,
// idepth_1..n], the inverse depths eliminated per point by a Schur complement. A weak
// prior pulls every inverse depth to 1 (fixes the scale gauge and keeps points sane while
// the baseline is too short). Initialization succeeds once the parallax
// |t_cur_first| * median(idepth) exceeds `min_parallax` with a low residual; the result is
// rescaled so that the median depth of frame 0's points is 1 (monocular scale is
// arbitrary).
#pragma once

#include <string>
#include <vector>

#include "frontend/coarse_tracker.h"
#include "frontend/image_pyramid.h"
#include "frontend/pixel_selector.h"
#include "graph/se3.h"

namespace dvio {

struct MonocularInitializerOptions {
  int num_points = 1500;            // candidate points in frame 0 (count)
  int num_levels = 4;               // pyramid levels used coarse to fine
  int iterations_per_level = 8;     // LM iterations per level and frame
  double huber_threshold = 9.0;     // intensity units
  double outlier_cutoff = 40.0;     // |r| above it: outlier (intensity units)
  double idepth_prior_weight = 1e3; // weight of (idepth - 1)^2 (intensity^2 units)
  double min_parallax = 0.05;       // |t| * median idepth needed to succeed (dimensionless)
  int min_frames = 3;               // frames after frame 0 before success is allowed
  int max_frames = 80;              // give up (restart on a new frame 0) after this many
  double max_rmse = 12.0;           // success needs RMSE below it (intensity units)
  double min_inlier_fraction = 0.8; // and at least this inlier fraction
};

class MonocularInitializer {
 public:
  enum class State { kNoFirstFrame, kNeedMore, kSuccess, kFailed };

  explicit MonocularInitializer(const MonocularInitializerOptions& options = {},
                                const PixelSelectorOptions& selector = {})
      : options_(options), selector_(selector) {}

  // Starts over with `first` as frame 0 (camera at level 0). Returns false when too few
  // points could be selected (a flat or black image); state stays kNoFirstFrame.
  bool SetFirstFrame(const ImagePyramid& first, const PinholeCamera& camera);
  // Aligns one more frame; returns the new state. After kSuccess, T_cur_first(),
  // points() and poses() are in the normalized scale.
  State AddFrame(const ImagePyramid& frame);

  State state() const { return state_; }
  const std::string& message() const { return message_; }
  const ImagePyramid& first_frame() const { return first_; }
  const SE3& T_cur_first() const { return T_cur_first_; }
  const AffineBrightness& brightness() const { return brightness_; }
  // T_k_first for every frame added (k = 1..), normalized scale after success.
  const std::vector<SE3>& poses() const { return poses_; }
  const std::vector<AffineBrightness>& brightnesses() const { return brightnesses_; }
  // Well-constrained points of frame 0 with their inverse depths (after success).
  std::vector<ReferencePoint> points() const;
  double last_rmse() const { return last_rmse_; }
  double last_parallax() const { return last_parallax_; }

 private:
  struct Point {
    Eigen::Vector2d pixel;  // level 0
    double idepth = 1.0;
    double hessian = 0.0;   // data part of d2E/d idepth^2 at the last linearization
    double energy = 0.0;    // last per-point energy
    int residuals = 0;
  };
  double Evaluate(const ImagePyramid& frame, int level, const SE3& T, const AffineBrightness& ab,
                  const std::vector<double>& idepths, Eigen::Matrix<double, 8, 8>* H_xx,
                  Eigen::Matrix<double, 8, 1>* g_x, std::vector<Eigen::Matrix<double, 8, 1>>* H_xr,
                  std::vector<double>* H_rr, std::vector<double>* g_r, int* n, int* n_out);

  MonocularInitializerOptions options_;
  PixelSelector selector_;
  State state_ = State::kNoFirstFrame;
  std::string message_;
  ImagePyramid first_;
  PinholeCamera camera_{1, 1, 1, 1, 0, 0};
  std::vector<Point> points_;
  SE3 T_cur_first_;
  AffineBrightness brightness_;
  std::vector<SE3> poses_;
  std::vector<AffineBrightness> brightnesses_;
  double last_rmse_ = 0.0;
  double last_parallax_ = 0.0;
};

}  // namespace dvio
