// Coarse-to-fine direct image alignment of a frame against a reference keyframe
// (PAPER.md eq. 12-13; DSO TPAMI 2018 sec. IV-A "Frame Tracking").
//
// Minimizes sum_points sum_pattern huber(r_k) with r_k from photometric_residual.h over
// T_cur_ref (frontend left tangent, converted to the graph convention in the result) and
// the affine brightness (a, b), by Levenberg-Marquardt (multiplicative diagonal damping) on
// each pyramid level from coarse to fine. Reference points are level-0 pixels with
// inverse depth; coarser levels use cell-averaged inverse depths (DSO's
// makeCoarseDepthL0). Pixels with |r| above the cutoff count as outliers (energy
// cutoff^2); if more than `max_outlier_fraction` are outliers the cutoff is doubled and
// the level re-linearized, as DSO does.
//
// Start: any initial T_cur_ref. ConstantVelocityStart() gives DSO's constant-velocity
// guess; the IMU-predicted T_cur_ref goes in the same argument.
#pragma once

#include <algorithm>
#include <array>
#include <functional>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/camera/camera_model.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/photometric_residual.h"
#include "dvio/graph/se3.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {

struct CoarseTrackerOptions {
  int num_levels = 5;                                 // pyramid levels used (<= pyramid's)
  std::vector<int> max_iterations = {10, 20, 50, 50, 50};  // per level (index = level)
  double huber_threshold = 9.0;      // intensity units (DSO setting_huberTH)
  double outlier_cutoff = 20.0;      // |r| above it: outlier (intensity units)
  double max_outlier_fraction = 0.6; // above it the cutoff is doubled (up to 3 times)
  // Levenberg-Marquardt on the one trust-region core (solvers/trust_region.h, options from
  // TrackerTrustRegionOptions): step (H + lambda diag(H)) inc = -g, i.e. H_ii (1 + lambda);
  // a step is accepted when it lowers the mean energy per valid residual (and leaves >= 6).
  double lambda_initial = 0.01;      // LM damping at the start of each level (dimensionless, x diag(H))
  double lambda_decrease = 2.0;      // accepted step: lambda /= it (dimensionless, > 1)
  double lambda_increase = 4.0;      // rejected step: lambda *= it (dimensionless, > 1)
  double lambda_min = 1e-6;          // floor of lambda (dimensionless, > 0)
  double lambda_max = 1e6;           // a rejection raising lambda above it ends the level
  double convergence_step = 1e-6;    // stop when |increment| falls below it (rad / m / 1)
  // Stop a level after an accepted step that lowers the mean energy by less than this
  // fraction (dimensionless; < 0: off, the original loop). Near the minimum the old loop ran
  // a tail of rejected steps (rounding-level cost changes, lambda x4 each) until |increment|
  // fell below convergence_step: of 68 iterations from a start 1 mm / 0.06 deg off (what a
  // constant-velocity or IMU prediction gives; frontend_bench), about 40 were that tail. A
  // good prediction converges in 2-4 accepted steps per level and stops here.
  double min_relative_decrease = 1e-4;
  // Stop a level after this many rejected steps in a row (0: off, the loop above alone).
  // Near a level's minimum the mean energy is not smooth at the scale of the remaining
  // step (residuals crossing the outlier cutoff, points entering or leaving the valid set),
  // so the accept test rejects step after step while lambda grows x lambda_increase, until
  // |increment| < convergence_step: on V1_01-replay (vio) 60 % of the tracker's iterations
  // were such chains (up to 12 per level), and a step accepted after one gained < 1e-5 of
  // the energy. With it > 0, max_iterations counts accepted steps (the core's rule,
  // solvers/trust_region.h max_consecutive_rejections).
  int max_consecutive_rejections = 2;
  bool estimate_a = true;            // optimize exp(a); else keep the initial a
  bool estimate_b = true;            // optimize b; else keep the initial b
  double brightness_prior = 0.0;     // weight on (a - a0)^2 + (b - b0)^2 (0: none)
  double photometric_sigma = 1.0;    // information = H / sigma^2 (intensity units)
  int min_residuals = 100;           // fewer valid pattern pixels: kTooFewPoints
  double max_rmse = 30.0;            // final RMSE above it: kDiverged (intensity units)
  double min_inlier_fraction = 0.3;  // final inlier fraction below it: kDiverged
  double max_abs_log_gain = 1.0;     // |a| above it (gain outside [1/e, e]): kDiverged
  // Linearize's kernel (photometric_residual.h SimdMode): auto = the batched kernel (one lane
  // per pattern pixel, full 8-vector Jacobians accumulated per lane; equal to the original to
  // rounding), off = the original per-point factored accumulation.
  SimdMode simd = SimdMode::kAuto;
  // With simd = auto: the batched kernel written with AVX2 intrinsics where the CPU has AVX2
  // (the lane loop's operations in the same order, so the same bits); false: the lane loop.
  bool avx2_kernel = true;

  template <typename V>
  void VisitFields(V& v) {
    v("num_levels", num_levels, "levels", "pyramid levels used (<= the pyramid's)", opt::Min(1),
      opt::Max(12));  // kMaxTrackerLevels
    v("max_iterations", max_iterations, "iterations", "LM iterations per level (index = level)");
    v("huber_threshold", huber_threshold, "intensity", "", opt::Above(0));
    v("outlier_cutoff", outlier_cutoff, "intensity", "|r| above it: outlier", opt::Above(0));
    v("max_outlier_fraction", max_outlier_fraction, "-", "above it the cutoff is doubled (up to 3 times)",
      opt::Min(0), opt::Max(1));
    v("lambda_initial", lambda_initial, "-", "LM damping at the start of each level (x diag H)", opt::Min(0));
    v("lambda_decrease", lambda_decrease, "-", "accepted step: lambda /= it", opt::Above(1));
    v("lambda_increase", lambda_increase, "-", "rejected step: lambda *= it", opt::Above(1));
    v("lambda_min", lambda_min, "-", "floor of lambda", opt::Above(0));
    v("lambda_max", lambda_max, "-", "a rejection raising lambda above it ends the level", opt::Above(0));
    v("convergence_step", convergence_step, "rad, m, -", "stop when |increment| falls below it", opt::Min(0));
    v("min_relative_decrease", min_relative_decrease, "-",
      "stop a level after an accepted step gaining less than this fraction of the mean energy (< 0: off)");
    v("max_consecutive_rejections", max_consecutive_rejections, "steps",
      "stop a level after this many rejected steps in a row (0: off; > 0: max_iterations counts accepted steps)",
      opt::Min(0));
    v("estimate_a", estimate_a, "", "optimize exp(a); else keep the initial a");
    v("estimate_b", estimate_b, "", "optimize b; else keep the initial b");
    v("brightness_prior", brightness_prior, "intensity^2", "weight on (a - a0)^2 + (b - b0)^2, 0: none", opt::Min(0));
    v("photometric_sigma", photometric_sigma, "intensity", "information = H / sigma^2", opt::Above(0));
    v("min_residuals", min_residuals, "residuals", "fewer valid pattern pixels: too few points", opt::Min(6));
    v("max_rmse", max_rmse, "intensity", "final RMSE above it: diverged", opt::Above(0));
    v("min_inlier_fraction", min_inlier_fraction, "-", "final inlier fraction below it: diverged", opt::Min(0),
      opt::Max(1));
    v("max_abs_log_gain", max_abs_log_gain, "-", "|a| above it: diverged", opt::Above(0));
    v("simd", simd, "", "Linearize kernel: auto = batched lanes (runtime AVX2 on x86-64), off = the original loop",
      opt::Names<SimdMode>{{{"auto", SimdMode::kAuto}, {"off", SimdMode::kOff}}});
    v("avx2_kernel", avx2_kernel, "",
      "with simd auto: the AVX2-intrinsics kernel where the CPU has AVX2 (same bits as the lane loop)");
  }
};

// Whether CoarseTrackerOptions::avx2_kernel can take effect on this CPU and build.
bool CoarseTrackerAvx2KernelAvailable();

// The trust-region core's options for one pyramid level of the tracker (max_iterations:
// that level's).
TrustRegionOptions TrackerTrustRegionOptions(const CoarseTrackerOptions& options, int max_iterations);

struct ReferencePoint {
  Eigen::Vector2d pixel;  // level-0 pixel in the reference image
  double idepth = 0.0;    // inverse depth of the z = 1 ray (1/m in the run's scale)
  double weight = 1.0;    // relative weight when averaging to coarse levels
};

// The most pyramid levels the tracker uses (CoarseTrackerOptions::num_levels' bound): a
// pyramid stops at sides below 8 pixels, so 12 levels already need a 32768-pixel image.
inline constexpr int kMaxTrackerLevels = 12;

enum class TrackingStatus { kOk, kNoReference, kTooFewPoints, kDiverged };
const char* ToString(TrackingStatus status);

struct TrackingResult {
  TrackingStatus status = TrackingStatus::kNoReference;
  SE3 T_cur_ref;
  AffineBrightness brightness;  // I_cur ~ exp(a) I_ref + b
  // 6x6 pose information (brightness marginalized by a Schur complement), at level 0, in
  // the graph convention only (the tracker's internal left increments are converted by
  // InformationRightOfCurRef / InformationRightOfRefCur, photometric_residual.h):
  Matrix6d information_right;      // graph convention, right perturbation of T_cur_ref
  Matrix6d information_ref_cur;    // graph convention, right perturbation of T_ref_cur
  double rmse = 0.0;               // sqrt(mean huber energy) at level 0 (intensity units)
  int num_residuals = 0;           // valid pattern pixels at level 0
  int num_outliers = 0;            // of those, above the cutoff
  double inlier_fraction = 0.0;
  int iterations = 0;              // summed over levels
  // Final RMSE per level (index = level; the first num_levels() entries are set, the rest 0).
  std::array<double, kMaxTrackerLevels> level_rmse{};
  // Flow of the level-0 points from ref to cur (pixels, RMS): full motion, translation
  // only (rotation-compensated, DSO's keyframe criterion), rotation only.
  double flow_full = 0.0;
  double flow_translation = 0.0;
  double flow_rotation = 0.0;
};

// T_cur_ref for frame k+1 from the last two: T_{k+1,ref} = (T_{k,ref} T_{k-1,ref}^-1) T_{k,ref}.
SE3 ConstantVelocityStart(const SE3& T_last_ref, const SE3& T_prev_ref);

// Sorts *v by (row, col) keeping the input order of equal keys: what std::stable_sort with
// that comparison gives (the result is unique), as two stable counting passes (by col, then
// by row) through *scratch. T has int members row and col. When the key ranges are wide
// (more than max(4096, 4 v->size()) values of either), std::stable_sort itself runs.
// SetReference's cell sort (a merge sort of its ~2000-6000 cells per level was ~1 % of a run).
template <typename T>
void StableSortByRowCol(std::vector<T>* v, std::vector<T>* scratch, std::vector<int>* counts) {
  const size_t n = v->size();
  if (n < 2) return;
  int r0 = (*v)[0].row, r1 = r0, c0 = (*v)[0].col, c1 = c0;
  for (const T& e : *v) {
    r0 = std::min(r0, e.row), r1 = std::max(r1, e.row);
    c0 = std::min(c0, e.col), c1 = std::max(c1, e.col);
  }
  const long long limit = std::max<long long>(4096, 4LL * static_cast<long long>(n));
  if (static_cast<long long>(r1) - r0 >= limit || static_cast<long long>(c1) - c0 >= limit) {
    std::stable_sort(v->begin(), v->end(),
                     [](const T& a, const T& b) { return a.row != b.row ? a.row < b.row : a.col < b.col; });
    return;
  }
  scratch->resize(n);
  auto pass = [&](const std::vector<T>& from, std::vector<T>* to, auto key, int lo, int hi) {
    counts->assign(static_cast<size_t>(hi - lo) + 2, 0);
    for (const T& e : from) ++(*counts)[static_cast<size_t>(key(e) - lo) + 1];
    for (size_t k = 1; k < counts->size(); ++k) (*counts)[k] += (*counts)[k - 1];
    for (const T& e : from) (*to)[static_cast<size_t>((*counts)[static_cast<size_t>(key(e) - lo)]++)] = e;
  };
  pass(*v, scratch, [](const T& e) { return e.col; }, c0, c1);
  pass(*scratch, v, [](const T& e) { return e.row; }, r0, r1);
}

class CoarseTracker {
 public:
  // Throws std::invalid_argument when options.num_levels exceeds kMaxTrackerLevels.
  explicit CoarseTracker(const CoarseTrackerOptions& options = {});

  const CoarseTrackerOptions& options() const { return options_; }

  // The reference keyframe: its pyramid (copied), the level-0 pinhole camera and points.
  void SetReference(const ImagePyramid& reference, const PinholeCamera& camera,
                    const std::vector<ReferencePoint>& points);
  bool has_reference() const { return !levels_.empty(); }
  int num_reference_points(int level) const { return static_cast<int>(levels_.at(level).points.size()); }
  // The levels a Track on `current` uses (its coarsest level is this - 1; 0 without a
  // reference).
  int NumLevelsFor(const ImagePyramid& current) const {
    return std::min({static_cast<int>(levels_.size()), current.num_levels(), kMaxTrackerLevels});
  }

  // The per-call buffers of Track, kept by a caller that tracks frame after frame (the
  // trust-region core's vectors, its summary and the level problem's right-hand side): a
  // repeat call then allocates nothing.
  struct TrackWorkspace {
    TrustRegionWorkspace trust_region;
    TrustRegionSummary summary;
    Eigen::VectorXd rhs;
  };

  // Aligns `current` (same camera) starting at T_cur_ref_init and brightness_init, coarse
  // to fine from level min(coarsest_level, levels - 1) (< 0: the coarsest).
  TrackingResult Track(const ImagePyramid& current, const SE3& T_cur_ref_init,
                       const AffineBrightness& brightness_init = {}, int coarsest_level = -1) const;
  // The same with the caller's workspace (same numbers, bit for bit).
  TrackingResult Track(const ImagePyramid& current, const SE3& T_cur_ref_init,
                       const AffineBrightness& brightness_init, int coarsest_level,
                       TrackWorkspace* workspace) const;

  // Gauss-Newton system at one level (8x8, order [dtheta, dp, a, b], frontend tangent),
  // for tests and for the photometric BA's reuse. Returns the huber energy.
  double Linearize(const ImagePyramid& current, int level, const SE3& T_cur_ref,
                   const AffineBrightness& ab, double cutoff, Eigen::Matrix<double, 8, 8>* H,
                   Eigen::Matrix<double, 8, 1>* g, int* num_residuals, int* num_outliers) const;

 private:
  struct LevelPoint {
    Eigen::Vector2d pixel;  // level-l pixel in the reference
    Eigen::Vector3d ray;    // K_l^-1 [pixel; 1]
    double idepth;
    std::array<float, kPatternSize> ref_intensity;
  };
  struct Level {
    PinholeCamera camera{1, 1, 1, 1, 0, 0};
    std::vector<LevelPoint> points;
    // The same points as arrays for the batched kernel (ray z = 1).
    std::vector<double> ray_x, ray_y, idepth;
    std::vector<std::array<float, kPatternSize>> ref;
  };
  double LinearizeOriginal(const ImagePyramid& current, int level, const SE3& T_cur_ref, const AffineBrightness& ab,
                           double cutoff, Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g,
                           int* num_residuals, int* num_outliers) const;
  double LinearizeBatched(const ImagePyramid& current, int level, const SE3& T_cur_ref, const AffineBrightness& ab,
                          double cutoff, Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g,
                          int* num_residuals, int* num_outliers) const;

  // E, H, g += the brightness prior's terms at (a, b).
  using BrightnessPrior = std::function<void(const AffineBrightness&, double*, Eigen::Matrix<double, 8, 8>*,
                                             Eigen::Matrix<double, 8, 1>*)>;

  // One reference point (level 0) or one cell's running sums (coarser levels) in SetReference.
  struct CellAccumulator {
    int row, col;
    double w, x, y, idepth;
  };

  CoarseTrackerOptions options_;
  std::vector<Level> levels_;
  std::vector<CellAccumulator> cell_scratch_;  // SetReference's buffer, kept between references
  std::vector<CellAccumulator> cell_sort_scratch_;  // StableSortByRowCol's buffers
  std::vector<int> cell_sort_counts_;
};

}  // namespace dvio
