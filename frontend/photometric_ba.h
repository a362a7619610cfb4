// Windowed photometric bundle adjustment over the keyframe window (DSO TPAMI 2018, sec. II-C
// and IV-A: the energy of eq. 4-5 over all active points and all window keyframes, solved
// by Gauss-Newton / Levenberg-Marquardt with the inverse depths eliminated by a Schur
// complement; PAPER.md eq. 12-13) with DSO's marginalization prior (sec. II-C/IV-C):
//
//  * ba.marginalize = true (default): a keyframe leaving the window is marginalized
//    (MarginalizePhotometricKeyframe): the points it hosts with enough used residual pairs
//    (and, with marginalize_out_of_view, points of other hosts that the incoming keyframe
//    does not see) are Schur-complemented out together with all their residuals (the
//    point block is diagonal), the existing prior is added, and the keyframe's 8 unknowns
//    are Schur-complemented with the engine's dense kernel (solvers/schur_complement.h) into
//    a MarginalPriorFactor (factors/marginal_prior_factor.h) over the remaining keyframes,
//    keys X(id) (pose) and Key('a', id) (affine [a, b]). Points that cannot be marginalized
//    are dropped; residuals of kept points into the leaving keyframe are dropped (DSO: that
//    keeps the points out of the prior). First-estimate Jacobians: a keyframe's
//    linearization point (PhotometricBAKeyframe::lin_*) is fixed when it first enters the
//    prior; from then on every residual's Jacobian w.r.t. it (adjoint, projection, affine
//    terms) is evaluated there, with the point at its current inverse depth, while the
//    residual itself and the image gradient are taken at the current estimate (DSO's
//    evalPT). The prior's gradient is S^T (S Local(x0, x) + r0) at the current estimate.
//    Gauge: once the window has a prior no keyframe is fixed (before the first
//    marginalization the oldest keyframe is, as DSO's strong prior on its first frame
//    holds it; that information then enters the prior); the 7 monocular null directions (SE(3) of the world
//    frame + scale, at the linearization points) are removed from every LM step: DSO's
//    minimum-norm projection (SOLVER_ORTHOGONALIZE_X_LATER, default), or with
//    anchor_oldest_pose the gauge component that keeps the oldest keyframe's pose (and no
//    scale component). The affine gauge is held by the brightness prior as DSO holds it by
//    its affine priors.
//  * ba.marginalize = false: the oldest `fixed_keyframes` keyframes are held fixed (pose and
//    brightness), which fixes the gauge (6 DoF of pose, brightness) and, with two or more,
//    the monocular scale; a leaving keyframe's information is dropped.
//
// Unknowns: per free keyframe k, x_k = [dtheta, dp, a, b] (graph convention: T_w_k <-
// T_w_k (Exp(dtheta), dp), absolute brightness (a_k, b_k) with I_k ~ exp(a_k) I_0 + b_k);
// per active point its inverse depth rho in its host keyframe.
//
// Residual of point p (host h, pixel u_h) in target keyframe t, pattern pixel o:
//   r = I_t(pi(T_t_h, u_h, rho) + o) - exp(a_t - a_h) (I_h(u_h + o) - b_h) - b_t
// with Huber weights (IRLS). The frontend's projection Jacobian is w.r.t. the LEFT
// perturbation xi of T_t_h; T_t_h = T_w_t^-1 T_w_h gives d xi / d x_h = Adj(T_t_h)
// (= LeftFromRight) and d xi / d x_t = -I.
//
// A (point, target) pair whose pattern energy exceeds `outlier_energy` (occlusion, wrong
// depth) is left out of a linearization; the in/outlier state is decided again at every
// linearization (as DSO re-evaluates its residuals), and a step is accepted when the
// energy over the pairs of the current linearization decreases (a pair that leaves the
// image costs `outlier_energy`, so energies stay comparable).
// Deterministic: fixed loop order, no threads.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/factors/marginal_prior_factor.h"
#include "dvio/camera/camera_model.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/photometric_residual.h"
#include "dvio/graph/se3.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {

struct PhotometricBAOptions {
  bool enabled = true;            // false: per-keyframe 1-D depth refinement of the points only
                                  // (VisualOdometry's RefineActivePoints), poses as tracked
  int max_iterations = 5;         // LM iterations per new keyframe
  int fixed_keyframes = 1;        // oldest keyframes held fixed (count, >= 1)
  double huber_threshold = 9.0;   // intensity units
  double outlier_energy = 8.0 * 12.0 * 12.0;  // pattern energy of a pair: excluded (intensity^2)
  // Levenberg-Marquardt on the one trust-region core (solvers/trust_region.h, options from
  // PhotometricBATrustRegionOptions): H_ii (1 + lambda) on every keyframe unknown and inverse
  // depth; a step is accepted when it lowers the energy.
  double lambda_initial = 1e-3;   // LM damping, relative to the Hessian diagonal
  double lambda_decrease = 2.0;   // accepted step: lambda /= it (dimensionless, > 1)
  double lambda_increase = 4.0;   // rejected step: lambda *= it (dimensionless, > 1)
  double lambda_min = 1e-7;       // floor of lambda (dimensionless, > 0)
  double lambda_max = 1e4;        // a rejection raising lambda above it ends the run
  // Added to each inverse depth's damped Hessian before the Schur elimination (keeps the
  // division finite for a point whose data curvature is rounding) (intensity^2 per idepth^2).
  double idepth_hessian_offset = 1e-9;
  double min_idepth = 1e-4;       // inverse depths clamped to [min_idepth, max_idepth] after
  double max_idepth = 1e4;        //   every step (1 / m in the run's scale)
  // Prior pulling free keyframe poses to their values before this call (intensity^2 per
  // rad^2 / per unit^2). Tiny against the data; it bounds steps along the monocular scale
  // direction, which the data leave free when only one keyframe is fixed.
  double pose_prior_weight = 1e2;
  double brightness_prior_weight = 1e2;  // same, for (a, b) (intensity^2 per unit^2)
  double min_relative_decrease = 1e-4;   // stop when an accepted step gains less (fraction)
  // DSO's marginalization prior (see the top of this file); false: fixed_keyframes fixed.
  bool marginalize = true;
  bool first_estimate_jacobians = true;  // with marginalize: FEJ for keyframes in the prior
  bool project_gauge = true;             // with marginalize: 7 gauge directions out of each step
  // With project_gauge: false (default) DSO's minimum-norm projection; true: the steps'
  // gauge component is chosen so that the oldest keyframe's pose does not move (and none
  // along the scale direction). Measured (camera-frame Sim(3) ATE of the final keyframes,
  // % of path): V1_01 s35 0.0104 vs 0.0195, V1_02 s7.5 0.0179 vs 0.0293, V1_01 s4 0.0177
  // vs 0.0174; the anchored steps fight the non-gauge-invariant damping and pose priors.
  bool anchor_oldest_pose = false;
  int min_pairs_to_marginalize = 2;      // used (in view, inlier) pairs a point needs (count)
  bool marginalize_out_of_view = true;   // points the incoming keyframe does not see leave too
  double prior_rank_tolerance = 1e-12;   // eigenvalues of the prior dropped below this x max
  // The LM candidates' energy (photometric_residual.h SimdMode): auto = intensity-only
  // sampling with the pattern pixels as lanes (same bits as off), off = the original loop.
  // auto also runs the Schur point updates (tiled_schur) and the marginalization's point
  // updates as AVX2 intrinsics where the CPU has AVX2 (the same operations: same bits).
  SimdMode simd = SimdMode::kAuto;
  // Software prefetch of the next point's target pixels in Linearize and the candidate
  // energies, and of the host rows the host patterns sample (changes no value; frontend_bench
  // BM_WindowBA 19.8 -> 17.6 ms CPU).
  bool prefetch = true;
  // true: a candidate step is evaluated by linearizing at it (its energy over the current
  // linearization's pairs summed in the same order, so the same value), and an accepted
  // candidate's linearization is the next one (no second pass over the images); false: an
  // intensity-only energy pass per candidate, then a linearization after acceptance. The same
  // values either way (tested); a rejected candidate costs a linearization instead.
  bool fused_candidates = true;
  // true: the Schur complement's point updates S -= Hcr_i Hcr_i^T / H_rr,i in 4 x 4 register
  // tiles over all points (each element still sums its points in order: the same bits as the
  // per-point rank updates of false).
  bool tiled_schur = true;
  // With tiled_schur: the points are taken in chunks of this many, every tile of the
  // triangle updated over one chunk before the next (the chunk's Hcr columns stay in L1
  // instead of one pass over all columns per tile). Each element still adds its points in
  // order: the same bits for every value. 0: one chunk of all points (the earlier loop
  // order). On V1_02_s7.5: 48 x 48 triangle, ~2500 points (1 MB of columns). With simd auto
  // on an AVX2 CPU the tiles' updates are AVX2 intrinsics (the same operations).
  int schur_chunk_points = 64;
  // With simd auto on an AVX2 CPU: Linearize projects each point into its targets four
  // targets at a time (AVX2 lanes, ProjectReferencePoint's operations per lane: the same
  // bits), at the current estimate and, with first-estimate Jacobians, at the linearization
  // points; false: one ProjectReferencePoint call per (point, target) and per FEJ pair.
  bool batched_projection = true;
  // With simd auto on an AVX2 CPU: Linearize's per-(point, target) products (D^T gg D,
  // D^T gI, ..., the Hcr column's Adj^T c) and their additions into the pair blocks and the
  // Hcr column as AVX2 lanes with the same operations per element (each length-2 inner
  // product has one order; Adj^T c keeps Eigen's order per element): the same bits; false:
  // the Eigen expressions. Default true since 2026-12-25: with the Eigen expressions the
  // program's speed depended on the link's inlining (LTO): a rebuild after an unrelated edit
  // (run_outputs.cc) left the 6x2 * 2x1 products and the 2x6 copies of this loop as calls
  // (4 % of a run in them) and V1_02_s7.5 vo took 7.76 s instead of 7.47; with the kernel both
  // builds took 7.0 s (the earlier measurement, on a build that inlined them, found no gain).
  bool pair_kernel = true;
  // With tiled_schur and simd auto on an AVX2 CPU: the Schur point updates leave out the
  // terms of a point's zero keyframe blocks in Hcr (keyframes that are neither its host nor
  // a target of a used pair; each left-out term is +-0 and adds nothing to an element that
  // is never -0, so the same bits; a point with a non-finite entry keeps every term).
  bool sparse_schur = true;
  // The pair's own contrast as its outlier bound (issue 13, the field scene's gain runaway;
  // docs/DESIGN.md "The pair's own contrast as the outlier bound"): with ratio > 0 a pair is an
  // outlier above min(outlier_energy, max(contrast_outlier_floor, ratio x 8 x exp(2 (a_t -
  // a_h)) x var(host pattern))): a misaligned pair costs about both patches' variances, so on a
  // low-contrast patch it stays under the fixed bound and, fitted, flattens the gain. 0: off
  // (the default: on the field renders ratio 2 holds 6 of 9 within 10 % local scale instead of
  // 5, but the held-out MH_05_s30 drifts 32x before a loss; the ten segments unchanged).
  double contrast_outlier_ratio = 0.0;
  double contrast_outlier_floor = 200.0;  // [intensity^2] the bound never below this
  // Flat targets (issue 13; docs/DESIGN.md "Flat targets"). A point at the wrong depth, above
  // all on a silhouette, lands on the flat background of the target and matches it well
  // enough to stay under the energy bound on a dark, low-contrast scene; a correct point
  // projects onto the gradient it was selected for. With G_t = sum over the pattern of
  // w |grad I_t|^2 (w the pair's Huber weights, grad the target's image gradient at the
  // projected pattern pixels), a pair is an outlier when
  //   G_t < min_target_gradient_ratio x exp(2 (a_t - a_h)) x G_h
  // (G_h the same sum of |grad I_h|^2 in the host; the affine model scales the target's
  // gradients by exp(a_t - a_h), so the test does not depend on the scene's contrast), or when
  //   G_t < min_target_gradient (DSO's absolute wJI2_sum < 2 test, in PointFrameResidual::
  //   linearize; its bound depends on the contrast: at 32 it drops 2/3 of the correct pairs of
  //   a room rendered at 15 % contrast).
  // Default 0.2: field renders within 10 % local scale 5 of 8 instead of 3 (one of the two
  // it fixed held out), the ten replay segments' VO keyframes 0.1447 -> 0.1490 % of path
  // summed, each still below DSO's. 0: off (both).
  double min_target_gradient_ratio = 0.2;  // [-]
  double min_target_gradient = 0.0;        // [intensity^2 / px^2]

  template <typename V>
  void VisitFields(V& v) {
    v("enabled", enabled, "", "false: per-keyframe 1-D depth refinement only, poses as tracked");
    v("max_iterations", max_iterations, "iterations", "LM iterations per new keyframe", opt::Min(0));
    v("fixed_keyframes", fixed_keyframes, "keyframes", "oldest keyframes held fixed (without marginalize)",
      opt::Min(1));
    v("huber_threshold", huber_threshold, "intensity", "", opt::Above(0));
    v("outlier_energy", outlier_energy, "intensity^2", "pattern energy of a pair: excluded", opt::Above(0));
    v("lambda_initial", lambda_initial, "-", "LM damping (x diag H)", opt::Min(0));
    v("lambda_decrease", lambda_decrease, "-", "accepted step: lambda /= it", opt::Above(1));
    v("lambda_increase", lambda_increase, "-", "rejected step: lambda *= it", opt::Above(1));
    v("lambda_min", lambda_min, "-", "floor of lambda", opt::Above(0));
    v("lambda_max", lambda_max, "-", "a rejection raising lambda above it ends the run", opt::Above(0));
    v("idepth_hessian_offset", idepth_hessian_offset, "intensity^2/idepth^2",
      "added to each inverse depth's damped Hessian", opt::Min(0));
    v("min_idepth", min_idepth, "1/m (run scale)", "inverse depths clamped to [min_idepth, max_idepth]",
      opt::Above(0));
    v("max_idepth", max_idepth, "1/m (run scale)", "", opt::Above(0));
    v("pose_prior_weight", pose_prior_weight, "intensity^2/rad^2", "pulls free poses to their values before the call",
      opt::Min(0));
    v("brightness_prior_weight", brightness_prior_weight, "intensity^2", "same, for (a, b)", opt::Min(0));
    v("min_relative_decrease", min_relative_decrease, "-", "stop when an accepted step gains less", opt::Min(0));
    v("marginalize", marginalize, "", "DSO's marginalization prior; false: fixed_keyframes fixed");
    v("first_estimate_jacobians", first_estimate_jacobians, "", "with marginalize: FEJ for keyframes in the prior");
    v("project_gauge", project_gauge, "", "with marginalize: 7 gauge directions out of each step");
    v("anchor_oldest_pose", anchor_oldest_pose, "", "gauge steps keep the oldest pose (false: minimum norm)");
    v("min_pairs_to_marginalize", min_pairs_to_marginalize, "pairs", "used pairs a point needs to be marginalized",
      opt::Min(1));
    v("marginalize_out_of_view", marginalize_out_of_view, "", "points the incoming keyframe does not see leave too");
    v("prior_rank_tolerance", prior_rank_tolerance, "-", "prior eigenvalues below this x max are dropped",
      opt::Min(0));
    v("simd", simd, "",
      "candidate energies, Schur and marginalization updates: auto = SIMD lanes (same bits), off = the original loops",
      opt::Names<SimdMode>{{{"auto", SimdMode::kAuto}, {"off", SimdMode::kOff}}});
    v("prefetch", prefetch, "", "prefetch the next point's target pixels (same values either way)");
    v("fused_candidates", fused_candidates, "",
      "candidates evaluated by a linearization kept if accepted (same values either way)");
    v("tiled_schur", tiled_schur, "", "Schur point updates in register tiles (same values either way)");
    v("schur_chunk_points", schur_chunk_points, "points",
      "tiled_schur: points per pass over the tiles, 0 = all (same values either way)", opt::Min(0));
    v("batched_projection", batched_projection, "",
      "simd auto + AVX2: Linearize's projections four targets per AVX2 step (same values either way)");
    v("pair_kernel", pair_kernel, "",
      "simd auto + AVX2: Linearize's per-pair products and block sums as AVX2 lanes (same values either way)");
    v("sparse_schur", sparse_schur, "",
      "tiled_schur + simd auto + AVX2: Schur point updates skip zero keyframe blocks (same values either way)");
    v("contrast_outlier_ratio", contrast_outlier_ratio, "-",
      "pair outlier above min(outlier_energy, max(floor, ratio 8 exp(2 a_th) var(host pattern))); 0: off",
      opt::Min(0));
    v("contrast_outlier_floor", contrast_outlier_floor, "intensity^2", "with contrast_outlier_ratio: the bound's floor",
      opt::Min(0));
    v("min_target_gradient_ratio", min_target_gradient_ratio, "-",
      "pair outlier when its Huber-weighted target gradient energy over the pattern is below ratio exp(2 (a_t - "
      "a_h)) x the host pattern's (0: off)",
      opt::Min(0));
    v("min_target_gradient", min_target_gradient, "intensity^2/px^2",
      "pair outlier when that target gradient energy is below this (DSO: 2; 0: off)", opt::Min(0));
  }
};

// The trust-region core's options for RunPhotometricBA.
TrustRegionOptions PhotometricBATrustRegionOptions(const PhotometricBAOptions& options);

struct PhotometricBAKeyframe {
  SE3 T_w_c;
  AffineBrightness brightness;         // absolute
  const PyramidLevel* image = nullptr;  // level 0
  int id = 0;                          // prior keys X(id), Key('a', id)
  // First-estimate linearization point (set when the keyframe enters the prior).
  bool has_lin = false;
  SE3 lin_T_w_c;
  AffineBrightness lin_brightness;
};

inline Key PhotometricPoseKey(int id) { return X(static_cast<uint64_t>(id)); }
inline Key PhotometricAffineKey(int id) { return Key('a', static_cast<uint64_t>(id)); }

struct PhotometricBAPoint {
  int host = 0;             // index into the keyframe vector
  Eigen::Vector2d pixel;    // level 0 in the host
  double idepth = 1.0;
  // Outputs.
  double hessian = 0.0;     // data curvature d2E/drho2 at the solution (intensity^2 / idepth^2)
  int num_pairs = 0;        // targets used (in view, not outliers) at the last linearization
  int num_outlier_pairs = 0;  // targets excluded as outliers there
  double energy = 0.0;      // final energy over its used pairs
};

struct PhotometricBASummary {
  int iterations = 0;       // LM iterations run
  int accepted = 0;         // steps accepted
  int num_pairs = 0;        // (point, target) pairs used at the last linearization
  int num_outlier_pairs = 0;  // pairs left out as outliers there
  double initial_energy = 0.0;
  double final_energy = 0.0;
};

// Optimizes keyframes (with options.marginalize and a prior all of them, the gauge projected
// out; with options.marginalize and no prior all but the oldest; else all but the first
// options.fixed_keyframes) and point inverse depths in place, with
// `prior` (keys of window keyframes only; nullptr: none). Keyframes ordered oldest first.
PhotometricBASummary RunPhotometricBA(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                      std::vector<PhotometricBAKeyframe>* keyframes,
                                      std::vector<PhotometricBAPoint>* points,
                                      const MarginalPriorFactor* prior = nullptr);

// The window's Gauss-Newton system at the current estimate (Jacobians at the linearization
// points of keyframes with has_lin when options.first_estimate_jacobians), over all
// keyframes (8 each: [dtheta, dp, a, b]) and the points with use[i] (all if empty):
//   H = sum w J_k J_k^T, g = sum w J_k r (keyframe blocks), Hcr (keyframe x point),
//   Hrr, gr (point diagonal), pair states per (point, target) (0 out of view, 1 used,
//   2 outlier), energy over the used pairs.
struct PhotometricWindowSystem {
  Eigen::MatrixXd H, Hcr;
  Eigen::VectorXd g;
  std::vector<double> Hrr, gr, point_energy;
  std::vector<uint8_t> pair;  // index i * num_keyframes + t
  double energy = 0.0;
};
PhotometricWindowSystem LinearizePhotometricWindow(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                                   const std::vector<PhotometricBAKeyframe>& keyframes,
                                                   const std::vector<PhotometricBAPoint>& points,
                                                   const std::vector<uint8_t>& use = {});

// The prior's H (S^T S, the first-estimate Jacobian) and gradient S^T r at the current
// estimate, added into the 8-per-keyframe blocks of (H, g); returns |r|^2 (its energy in the
// BA's units). Throws std::invalid_argument if a key is not a window keyframe.
double AddPhotometricPrior(const MarginalPriorFactor& prior, const std::vector<PhotometricBAKeyframe>& keyframes,
                           Eigen::MatrixXd* H, Eigen::VectorXd* g);

// The 7 gauge directions of the window (columns: rotation, translation of the world frame,
// scale about its origin) in the keyframes' 8-blocks, at each keyframe's linearization point
// (has_lin, when at_linearization_points) or current estimate; with points (inverse depths,
// current) appended when given.
Eigen::MatrixXd PhotometricGaugeDirections(const std::vector<PhotometricBAKeyframe>& keyframes,
                                           const std::vector<PhotometricBAPoint>* points = nullptr,
                                           bool at_linearization_points = true);

enum class PointFate : uint8_t { kKept = 0, kMarginalized = 1, kDropped = 2 };

struct PhotometricMarginalization {
  std::shared_ptr<MarginalPriorFactor> prior;  // over the remaining keyframes (nullptr: none)
  std::vector<PointFate> fate;                 // per input point
  int num_marginalized = 0, num_dropped = 0;
  int prior_rank = 0;
  bool non_finite = false;  // the information was not finite: no prior, linearization points cleared
};

// Marginalizes keyframe `leaving` (DSO's rules, see the top): points hosted by it, and the
// points with out_of_view[i] when options.marginalize_out_of_view, are marginalized when they
// have at least min_pairs_to_marginalize used pairs, else dropped; `prior` (may be null) is
// folded in. Sets the linearization point of every remaining keyframe that has none (the
// current estimate). The caller removes the keyframe and every point whose fate is not kept.
PhotometricMarginalization MarginalizePhotometricKeyframe(const PinholeCamera& camera,
                                                          const PhotometricBAOptions& options, int leaving,
                                                          std::vector<PhotometricBAKeyframe>* keyframes,
                                                          const std::vector<PhotometricBAPoint>& points,
                                                          const std::vector<uint8_t>& out_of_view,
                                                          const MarginalPriorFactor* prior);

using Vector17 = Eigen::Matrix<double, 17, 1>;

// What one (host, target) keyframe pair shares: T_t_h = T_w_t^-1 T_w_h, its adjoint (d xi /
// d x_host for the pose) and the brightness terms.
struct PhotometricBAFramePair {
  SE3 T_t_h;
  Matrix6d adj;      // LeftFromRight(T_t_h)
  double ea = 1.0;   // exp(a_t - a_h)
  double b_h = 0.0, b_t = 0.0;
  PhotometricBAFramePair() = default;
  PhotometricBAFramePair(const SE3& T_w_h, const AffineBrightness& ab_h, const SE3& T_w_t,
                         const AffineBrightness& ab_t)
      : T_t_h(T_w_t.inverse() * T_w_h), adj(LeftFromRight(T_t_h)), ea(std::exp(ab_t.a - ab_h.a)), b_h(ab_h.b),
        b_t(ab_t.b) {}
};

// The pattern's samples around a projected centre u (inside with border kPatternRadius + 1):
// f(k, r_k, grad_k, ih_k) for every pattern pixel, as EvaluatePhotometricBAPattern.
template <typename Sampler, typename F>
void SamplePhotometricBAPattern(const PhotometricBAFramePair& fp, const Sampler& target, const Eigen::Vector2d& u,
                                const std::array<float, kPatternSize>& host_pattern, F&& f) {
  for (int k = 0; k < kPatternSize; ++k) {
    const Eigen::Vector3f s = target.Interpolate(static_cast<float>(u.x() + kResidualPattern[k][0]),
                                                 static_cast<float>(u.y() + kResidualPattern[k][1]));
    const double ih = host_pattern[k] - fp.b_h;
    f(k, s[0] - (fp.ea * ih + fp.b_t), Eigen::Vector2d(s[1], s[2]), ih);
  }
}

// The pattern of one point in one target: calls f(k, r_k, grad_k, ih_k) for every pattern
// pixel k (grad_k: target image gradient at the warped pixel, ih_k = I_h - b_h), after
// projecting the centre once (d_u_d_xi / d_u_d_rho: its Jacobians w.r.t. the left tangent
// of T_t_h and rho, filled when non-null). Returns false (no call) when the point does not
// project into the target with its pattern inside. Sampler: Inside(x, y, border) and
// Interpolate(x, y) -> (I, dI/dx, dI/dy) as PyramidLevel (an analytic image in tests).
template <typename Sampler, typename F>
bool EvaluatePhotometricBAPattern(const PinholeCamera& cam, const PhotometricBAFramePair& fp, const Sampler& target,
                                  const Eigen::Vector2d& pixel, double rho,
                                  const std::array<float, kPatternSize>& host_pattern, Matrix26* d_u_d_xi,
                                  Eigen::Vector2d* d_u_d_rho, F&& f) {
  const Eigen::Vector3d ray((pixel.x() - cam.cx()) / cam.fx(), (pixel.y() - cam.cy()) / cam.fy(), 1.0);
  Eigen::Vector2d u;
  if (!ProjectReferencePoint(cam, fp.T_t_h, ray, rho, &u, d_u_d_xi, d_u_d_rho)) return false;
  if (!target.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), kPatternRadius + 1.0f)) return false;
  SamplePhotometricBAPattern(fp, target, u, host_pattern, f);
  return true;
}

// The full Jacobian of r_k w.r.t. [x_host (8), x_target (8), rho] from the pattern's
// shared parts (the reference the factored accumulation in RunPhotometricBA is tested
// against).
inline Vector17 PhotometricBAJacobian(const PhotometricBAFramePair& fp, const Matrix26& d_u_d_xi,
                                      const Eigen::Vector2d& d_u_d_rho, const Eigen::Vector2d& grad, double ih) {
  Vector17 J;
  const Eigen::Matrix<double, 1, 6> d_r_d_xi = grad.transpose() * d_u_d_xi;  // left tangent of T_t_h
  J.segment<6>(0) = (d_r_d_xi * fp.adj).transpose();
  J[6] = fp.ea * ih;   // a_host
  J[7] = fp.ea;        // b_host
  J.segment<6>(8) = -d_r_d_xi.transpose();
  J[14] = -fp.ea * ih;  // a_target
  J[15] = -1.0;         // b_target
  J[16] = grad.dot(d_u_d_rho);
  return J;
}

// Calls f(k, r_k, J_k) for every pattern pixel (J_k from PhotometricBAJacobian when
// with_jacobian, else zero). Returns false when the point is not in view.
template <typename Sampler, typename F>
bool EvaluatePhotometricBAPair(const PinholeCamera& cam, const SE3& T_w_h, const AffineBrightness& ab_h,
                               const SE3& T_w_t, const AffineBrightness& ab_t, const Sampler& target,
                               const Eigen::Vector2d& pixel, double rho,
                               const std::array<float, kPatternSize>& host_pattern, bool with_jacobian, F&& f) {
  const PhotometricBAFramePair fp(T_w_h, ab_h, T_w_t, ab_t);
  Matrix26 d_u_d_xi;
  Eigen::Vector2d d_u_d_rho;
  return EvaluatePhotometricBAPattern(
      cam, fp, target, pixel, rho, host_pattern, with_jacobian ? &d_u_d_xi : nullptr,
      with_jacobian ? &d_u_d_rho : nullptr, [&](int k, double r, const Eigen::Vector2d& grad, double ih) {
        f(k, r, with_jacobian ? PhotometricBAJacobian(fp, d_u_d_xi, d_u_d_rho, grad, ih) : Vector17::Zero().eval());
      });
}

}  // namespace dvio
