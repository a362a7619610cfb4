// Monocular initialization by two-view direct alignment with per-point inverse depths
// (after DSO's CoarseInitializer, TPAMI 2018 sec. IV-D / code "CoarseInitializer"):
// frame 0's candidate points start at inverse depth 1 and each later frame is aligned to
// frame 0 by Levenberg-Marquardt over [T_cur_first (6, frontend left tangent), a, b,
// idepth_1..n], the inverse depths eliminated per point by a Schur complement. A weak
// prior pulls every inverse depth to 1 (fixes the scale gauge and keeps points sane while
// the baseline is too short), and DSO's alpha regularizer (below) keeps the translation at
// zero until rotation alone can no longer explain the images. Initialization succeeds
// frames_after_snap frames after that "snap", once the parallax
// |t_cur_first| * median(idepth) exceeds `min_parallax` with a low residual; the result is
// rescaled so that the median depth of frame 0's points is 1 (monocular scale is
// arbitrary).
#pragma once

#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/frontend/coarse_tracker.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/graph/se3.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {

struct MonocularInitializerOptions {
  int num_points = 1500;            // candidate points in frame 0 (count)
  int num_levels = 4;               // pyramid levels used coarse to fine
  int iterations_per_level = 8;     // LM iterations per level and frame
  // Levenberg-Marquardt on the one trust-region core (solvers/trust_region.h, options from
  // InitializerTrustRegionOptions): the damped system is H_ii (1 + lambda) on the 8 frame
  // unknowns and on every inverse depth; a step is accepted when it lowers the energy.
  double lambda_initial = 0.1;      // LM damping at the start of each level (dimensionless, x diag(H))
  double lambda_decrease = 2.0;     // accepted step: lambda /= it (dimensionless, > 1)
  double lambda_increase = 4.0;     // rejected step: lambda *= it (dimensionless, > 1)
  double lambda_min = 1e-5;         // floor of lambda (dimensionless, > 0)
  double lambda_max = 1e5;          // a rejection raising lambda above it ends the level
  double convergence_step = 1e-7;   // stop when |frame increment| (8 unknowns) falls below it (rad / unit / 1)
  double min_idepth = 1e-3;         // inverse depths clamped to [min_idepth, max_idepth] after
  double max_idepth = 50.0;         //   every step (1 / unit, initializer scale: median about 1)
  double huber_threshold = 9.0;     // intensity units
  double outlier_cutoff = 40.0;     // |r| above it: outlier (intensity units)
  // Weight of (idepth - 1)^2 (intensity^2 units). It stays on after the motion is found, so
  // at small parallax it squashes the depth range (near points too far, far points too near)
  // and the first map's scale disagrees with the motion: 1e3 gave depth ratios 1.14..0.83
  // (nearest..farthest quarter) on MH_01-replay and ATE 5.7% of path; 30 gives 1.3%, and the
  // default sequence 0.14% instead of 5.4%, at +0.05% on V1_01-replay (0.56 -> 0.61%).
  // With coupling_weight > 0 only until the snap (then DSO's neighbour coupling replaces it).
  double idepth_prior_weight = 30.0;
  // After the snap (DSO CoarseInitializer couplingWeight, regWeight, optReg), when > 0: every
  // inverse depth is pulled with weight coupling_weight towards its regularized value iR
  // instead of towards 1, iR = (1 - neighbour_weight) idepth + neighbour_weight * median(iR
  // of the num_neighbours nearest candidates in the image), updated after every accepted
  // step, and the first keyframe's points get iR (DSO). Off by default: with 1 (DSO's value)
  // the V1_02-replay start's parallax came out 1.003x the truth instead of 1.09x
  // (InitializerReplayTest), but the textured-room start's depths got worse (relative error
  // median / p90 0.0030 / 0.0139 instead of 0.0018 / 0.0051, direction 1.15 instead of 0.45
  // deg; RecoversStructureUpToScale), and the two tuning segments tied (docs/DESIGN.md).
  // <= 0: the pull towards 1 with idepth_prior_weight stays on after the snap.
  double coupling_weight = 0.0;     // intensity^2 units (DSO couplingWeight: 1)
  double neighbour_weight = 0.8;    // share of the neighbours' median in iR (0..1, DSO regWeight)
  int num_neighbours = 10;          // nearest candidates (level-0 pixel distance) per point
  // DSO's "alpha" regularizer against the rotation-translation ambiguity of small motions:
  // energy alpha_weight * n |t|^2 (n: points) while alpha_weight |t|^2 <= alpha_cap, then a
  // constant alpha_cap * n; while on it also pulls the inverse depths to 1 with weight
  // alpha_weight, and every new frame starts from zero translation and unit depths. So the
  // image motion is explained by rotation until the translation is needed; the first frame
  // whose solution switches it off "snaps" (DSO CoarseInitializer alphaW, alphaK, snapped).
  double alpha_weight = 150.0 * 150.0;  // intensity^2 per point per unit^2 (DSO alphaW); <= 0: off
  double alpha_cap = 2.5 * 2.5;         // intensity^2 per point (DSO alphaK)
  // Frame 2 starts from the constant velocity of frames 0 -> 1 (true) or at frame 1's pose.
  bool constant_velocity_from_first = true;
  int frames_after_snap = 5;            // success no sooner than this many frames after the snap
  bool snap_hypotheses = true;          // at the snap, also try 26 translation directions
  // A snap at frame 1 (no rotation-only frame before it) also restarts the 26 directions from
  // the rotation of a rotation-only fit of the frame (translation held at zero), not only from
  // the solution's: such a snap can leave the rotation near zero and explain the motion by
  // translation (MH_01-replay from 90 s: 59 deg off, the energy at the truth 2.7x lower); with
  // the seed 0.4 deg. Off by default: on the held-out MH_05 field segment the VO drifted far
  // more from a start 0.9 instead of 0.7 deg off (docs/DESIGN.md, the numbers).
  bool snap_rotation_seed = false;
  // Before success, try the 26 directions again; a lower-energy solution more than
  // recheck_min_angle_deg from the kept one replaces it and restarts the settling. On
  // MH_03-replay from 20 s the snap (parallax 0.011) chose a direction 68 deg off that later
  // frames did not leave (final-keyframe ATE 1.01% of path instead of 0.016%).
  bool recheck_directions = true;
  double recheck_min_angle_deg = 10.0;  // [deg]
  // The 26 restarts (snap and re-check) are compared with the kept solution on the data
  // energy of the points in view in both (true) or on the whole-frame energy with its
  // out-of-view penalty (false).
  bool compare_common_points = true;
  // A third view for the re-check: a wrong direction with free inverse depths can fit two
  // views (each depth slides along its epipolar line to some match on low-contrast texture)
  // but not a third. A re-checked replacement must also fit up to recheck_views earlier
  // frames after the snap better than the kept solution: each view's pose and affine
  // brightness are refitted with each solution's inverse depths held fixed, and the data
  // energies are compared on the points in view in both (summed over the views). 0: off
  // (the current frame alone decides). The frames after the snap are kept for it, thinned
  // to at most recheck_view_buffer (every other one dropped when full).
  int recheck_views = 2;            // (frames)
  int recheck_view_buffer = 8;      // (frames)
  double min_parallax = 0.05;       // |t| * median idepth needed to succeed (dimensionless)
  // A larger parallax before success is a diverged solution: restart on a new frame 0 (<= 0:
  // off). Correct starts ended at 0.05-0.23 (field-scene V2_02-replay, 14 starts; the ten
  // EuRoC-replay starts).
  double max_parallax = 1.0;        // (dimensionless)
  int min_frames = 3;               // frames after frame 0 before success is allowed
  int max_frames = 80;              // give up (restart on a new frame 0) after this many
  double max_rmse = 12.0;           // success needs the inlier RMSE below it (intensity units)
  double min_inlier_fraction = 0.8; // and at least this inlier fraction (of in-view residuals)
  // Evaluate's per-frame-0 terms (each point's ray and its 8 pattern intensities in frame 0,
  // per level) computed once per frame 0 instead of at every evaluation, and the 8x8 rank
  // update written out (true); false: the original per-evaluation interpolation and Eigen's
  // rankUpdate; and SolveDamped's Schur update on S's lower triangle only (mirrored). The
  // same operations per element either way, so the same bits (issue 14: the 26
  // restarts x levels x iterations made Evaluate ~12 % of a vio run).
  bool cached_evaluate = true;
  // With cached_evaluate, where the CPU has AVX2: a point's residuals' updates of H (its
  // upper triangle, which Evaluate keeps: columns 0-3 as one 4-double piece, 4-7 as two),
  // g and H_xr done in 4-double lanes after the point's residuals, each element the same
  // products added in residual order (no FMA): the same bits as the 2-double columns; and
  // SolveDamped's Schur update of the lower triangle over all points as 4-double lanes (the
  // same product, division and subtraction per element, in point order); and Evaluate's
  // per-residual terms (residual, Huber weight and energy, Jacobian) with a point's 8
  // residuals as two 4-double lanes, branches as blends (ResidualTermsAvx2; the same bits).
  bool avx2_accumulate = true;

  template <typename V>
  void VisitFields(V& v) {
    v("num_points", num_points, "points", "candidate points in frame 0", opt::Min(1));
    v("num_levels", num_levels, "levels", "pyramid levels used coarse to fine", opt::Min(1));
    v("iterations_per_level", iterations_per_level, "iterations", "LM iterations per level and frame", opt::Min(1));
    v("lambda_initial", lambda_initial, "-", "LM damping at the start of each level (x diag H)", opt::Min(0));
    v("lambda_decrease", lambda_decrease, "-", "accepted step: lambda /= it", opt::Above(1));
    v("lambda_increase", lambda_increase, "-", "rejected step: lambda *= it", opt::Above(1));
    v("lambda_min", lambda_min, "-", "floor of lambda", opt::Above(0));
    v("lambda_max", lambda_max, "-", "a rejection raising lambda above it ends the level", opt::Above(0));
    v("convergence_step", convergence_step, "rad, unit, -", "stop when |frame increment| falls below it", opt::Min(0));
    v("min_idepth", min_idepth, "1/unit", "inverse depths clamped to [min_idepth, max_idepth]", opt::Above(0));
    v("max_idepth", max_idepth, "1/unit", "", opt::Above(0));
    v("huber_threshold", huber_threshold, "intensity", "", opt::Above(0));
    v("outlier_cutoff", outlier_cutoff, "intensity", "|r| above it: outlier", opt::Above(0));
    v("idepth_prior_weight", idepth_prior_weight, "intensity^2", "weight of (idepth - 1)^2", opt::Min(0));
    v("alpha_weight", alpha_weight, "intensity^2/point/unit^2", "DSO alphaW, <= 0: off");
    v("alpha_cap", alpha_cap, "intensity^2/point", "DSO alphaK", opt::Min(0));
    v("frames_after_snap", frames_after_snap, "frames", "success no sooner after the snap", opt::Min(0));
    v("coupling_weight", coupling_weight, "intensity^2", "after the snap: pull towards iR (DSO couplingWeight), <= 0: off");
    v("neighbour_weight", neighbour_weight, "-", "share of the neighbours' median in iR", opt::Min(0), opt::Max(1));
    v("num_neighbours", num_neighbours, "points", "nearest candidates per point for iR", opt::Min(0));
    v("constant_velocity_from_first", constant_velocity_from_first, "", "frame 2 starts from the velocity of frames 0 -> 1");
    v("snap_hypotheses", snap_hypotheses, "", "at the snap, also try 26 translation directions");
    v("snap_rotation_seed", snap_rotation_seed, "", "the snap's restarts also from a rotation-only fit's rotation");
    v("recheck_directions", recheck_directions, "", "before success, try the 26 directions again");
    v("recheck_min_angle_deg", recheck_min_angle_deg, "deg", "a re-checked direction replaces the kept one beyond it",
      opt::Min(0));
    v("compare_common_points", compare_common_points, "",
      "restarts compared on the points in view in both (false: whole-frame energy)");
    v("recheck_views", recheck_views, "frames",
      "a re-checked replacement must also fit this many earlier frames better (0: off)", opt::Min(0));
    v("recheck_view_buffer", recheck_view_buffer, "frames", "frames after the snap kept for it (thinned)",
      opt::Min(1));
    v("min_parallax", min_parallax, "-", "|t| x median idepth needed to succeed", opt::Min(0));
    v("max_parallax", max_parallax, "-", "a larger parallax before success: diverged, restart (<= 0: off)");
    v("min_frames", min_frames, "frames", "frames after frame 0 before success is allowed", opt::Min(1));
    v("max_frames", max_frames, "frames", "give up (new frame 0) after this many", opt::Min(1));
    v("max_rmse", max_rmse, "intensity", "success needs the inlier RMSE below it", opt::Above(0));
    v("min_inlier_fraction", min_inlier_fraction, "-", "... and at least this inlier fraction", opt::Min(0),
      opt::Max(1));
    v("cached_evaluate", cached_evaluate, "",
      "frame 0's rays and pattern intensities cached per level, symmetric Schur update (false: the original; same bits)");
    v("avx2_accumulate", avx2_accumulate, "",
      "cached_evaluate on AVX2: residual terms, a point's H, g, H_xr updates and the Schur update in 4-double lanes "
      "(same bits)");
  }
};

// The trust-region core's options for one pyramid level of the initializer.
TrustRegionOptions InitializerTrustRegionOptions(const MonocularInitializerOptions& options);

class MonocularInitializerProblem;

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
  // Frame 0's candidate pixels (level 0), in the order of the inverse depths below.
  std::vector<Eigen::Vector2d> candidate_pixels() const;
  // Their current inverse depths (the optimizer's scale; normalized after success).
  std::vector<double> candidate_idepths() const;
  // The optimizer's normal equations at one level at (T, ab, idepths): 8x8 over [dtheta, dp,
  // a, b] (frontend left tangent), per point its coupling H_xr, curvature H_rr and gradient
  // g_r of the inverse depth, priors included; returns the energy. For tests (leaves the
  // initializer unchanged).
  double LinearizeAt(const ImagePyramid& frame, int level, const SE3& T, const AffineBrightness& ab,
                     const std::vector<double>& idepths, Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g,
                     std::vector<Eigen::Matrix<double, 8, 1>>* H_xr, std::vector<double>* H_rr,
                     std::vector<double>* g_r) const;
  double last_rmse() const { return last_rmse_; }
  double last_parallax() const { return last_parallax_; }
  // Share of the last solution's residuals whose points project into the frame (0..1).
  double last_in_view_fraction() const { return last_in_view_; }
  // True once the translation needed to explain the images outweighed the alpha prior.
  bool snapped() const { return snapped_at_ >= 0; }

 private:
  struct Point {
    Eigen::Vector2d pixel;  // level 0
    double idepth = 1.0;
    std::vector<int> neighbours;  // nearest other candidates (num_neighbours)
    double hessian = 0.0;   // data part of d2E/d idepth^2 at the last linearization
    double energy = 0.0;    // last per-point energy
    int residuals = 0;
  };
  // Where the inverse depths are pulled while the alpha prior is off: towards 1 with
  // idepth_prior_weight until the snap, then (coupling on) towards iR with coupling_weight.
  struct DepthRegularizer {
    bool coupled = false;           // after the snap, coupling_weight > 0
    std::vector<double> target;     // iR (1 until coupled)
  };
  // Weight and target of point i's inverse-depth prior in a state whose alpha prior is
  // on / off; energy, gradient and curvature of it at rho are added.
  void AddDepthPrior(const DepthRegularizer& reg, size_t i, bool alpha_on, double rho, double* e, double* g,
                     double* h) const;
  // The snap's 26 direction restarts from (T, ab, idepths) on `frame` (regularizers start
  // from reg_start); replaces them and reg_ with the lowest energy one, true if replaced.
  // common_ratio (if given and replaced): the winner's data energy over the kept one's, on
  // the points in view in both.
  // R_seed (if given): every direction is also restarted from this rotation.
  bool TryDirections(const ImagePyramid& frame, const DepthRegularizer& reg_start, SE3* T, AffineBrightness* ab,
                     std::vector<double>* idepths, double* common_ratio = nullptr, const SO3* R_seed = nullptr);
  // The pose and affine brightness of `frame` fitted (coarse-to-fine LM over the 8 frame
  // unknowns) with the inverse depths held fixed, from (T, ab); returns the level-0 data
  // energy per point (-1: out of view) in *e.
  // rotation_only: the translation stays as given (zero: a rotation-only fit).
  void FitView(const ImagePyramid& frame, const std::vector<double>& idepths, SE3* T, AffineBrightness* ab,
               std::vector<double>* e, bool rotation_only = false);
  // Sums over the kept earlier views (up to recheck_views, spread over the path so far) of
  // the data energy of the points in view in both solutions, each view refitted with the kept
  // solution (T, idepths) and with the replacement (T_r, idepths_r); false when no view.
  bool CompareOnEarlierViews(const SE3& T, const std::vector<double>& idepths, const SE3& T_r,
                             const std::vector<double>& idepths_r, double* s_kept, double* s_repl, int* views);
  // DSO optReg: iR from the current inverse depths and the neighbours' iR.
  void UpdateRegularizer(const std::vector<double>& idepths, DepthRegularizer* reg) const;
  double Evaluate(const ImagePyramid& frame, int level, const SE3& T, const AffineBrightness& ab,
                  const std::vector<double>& idepths, Eigen::Matrix<double, 8, 8>* H_xx,
                  Eigen::Matrix<double, 8, 1>* g_x, std::vector<Eigen::Matrix<double, 8, 1>>* H_xr,
                  std::vector<double>* H_rr, std::vector<double>* g_r, int* n, int* n_out,
                  double* prior_energy, bool* alpha_on, const DepthRegularizer& reg);

  // Coarse-to-fine LM from (T, ab, idepths) on `frame`; returns the level-0 energy. `reg`
  // becomes coupled at the first accepted state with the alpha prior off (coupling on).
  double Optimize(const ImagePyramid& frame, SE3* T, AffineBrightness* ab, std::vector<double>* idepths,
                  bool* alpha_on, DepthRegularizer* reg);
  friend class MonocularInitializerProblem;

  MonocularInitializerOptions options_;
  PixelSelector selector_;
  State state_ = State::kNoFirstFrame;
  std::string message_;
  ImagePyramid first_;
  PinholeCamera camera_{1, 1, 1, 1, 0, 0};
  std::vector<Point> points_;
  // Per level (below min(num_levels, frame 0's levels)), with cached_evaluate: each point's
  // ray in frame 0 and its kPatternSize frame-0 intensities (point-major).
  struct LevelCache {
    std::vector<Eigen::Vector3d> rays;
    std::vector<float> intensities;
  };
  std::vector<LevelCache> level_cache_;
  void BuildLevelCache();
  DepthRegularizer reg_;
  SE3 T_cur_first_;
  AffineBrightness brightness_;
  std::vector<SE3> poses_;
  std::vector<AffineBrightness> brightnesses_;
  double last_rmse_ = 0.0;
  double last_parallax_ = 0.0;
  int snapped_at_ = -1;
  struct EvalStats {
    int in_view = 0;         // residuals of points projecting into the frame
    int inliers = 0;         // of those, below the outlier cutoff
    double inlier_energy = 0.0;
  };
  EvalStats eval_;           // of the last Evaluate call
  // Frames after the snap for the re-check's earlier views: index into poses_, pyramid.
  struct View {
    size_t pose = 0;
    ImagePyramid pyramid;
  };
  std::vector<View> views_;
  int view_stride_ = 1;      // keep every view_stride_-th frame (doubles when thinned)
  int views_skipped_ = 0;
  std::string recheck_note_;  // a replacement the earlier views rejected (success message)
  double last_in_view_ = 0.0;  // last_in_view_fraction()
};

}  // namespace dvio
