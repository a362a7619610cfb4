// Windowed photometric bundle adjustment over the keyframe window (DSO TPAMI 2018, sec. II-C
// and IV-A: the energy of eq. 4-5 over all active points and all window keyframes, solved
// by Gauss-Newton / Levenberg-Marquardt with the inverse depths eliminated by a Schur
// complement; PAPER.md eq. 12-13), without DSO's marginalization prior: the oldest
// `fixed_keyframes` keyframes are held fixed (pose and brightness), which fixes the gauge
// (6 DoF of pose, brightness) and, with two or more, the monocular scale.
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
#include <vector>

#include "dvio/frontend/camera_model.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/photometric_residual.h"
#include "dvio/graph/se3.h"

namespace dvio {

struct PhotometricBAOptions {
  bool enabled = true;            // false: per-keyframe 1-D depth refinement of the points only
                                  // (VisualOdometry's RefineActivePoints), poses as tracked
  int max_iterations = 5;         // LM iterations per new keyframe
  int fixed_keyframes = 1;        // oldest keyframes held fixed (count, >= 1)
  double huber_threshold = 9.0;   // intensity units
  double outlier_energy = 8.0 * 12.0 * 12.0;  // pattern energy of a pair: excluded (intensity^2)
  double lambda_initial = 1e-3;   // LM damping, relative to the Hessian diagonal
  // Prior pulling free keyframe poses to their values before this call (intensity^2 per
  // rad^2 / per unit^2). Tiny against the data; it bounds steps along the monocular scale
  // direction, which the data leave free when only one keyframe is fixed.
  double pose_prior_weight = 1e2;
  double brightness_prior_weight = 1e2;  // same, for (a, b) (intensity^2 per unit^2)
  double min_relative_decrease = 1e-4;   // stop when an accepted step gains less (fraction)
};

struct PhotometricBAKeyframe {
  SE3 T_w_c;
  AffineBrightness brightness;         // absolute
  const PyramidLevel* image = nullptr;  // level 0
};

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

// Optimizes keyframes (all but the first options.fixed_keyframes) and point inverse depths
// in place. Keyframes must be ordered oldest first.
PhotometricBASummary RunPhotometricBA(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                      std::vector<PhotometricBAKeyframe>* keyframes,
                                      std::vector<PhotometricBAPoint>* points);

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
  for (int k = 0; k < kPatternSize; ++k) {
    const Eigen::Vector3f s = target.Interpolate(static_cast<float>(u.x() + kResidualPattern[k][0]),
                                                 static_cast<float>(u.y() + kResidualPattern[k][1]));
    const double ih = host_pattern[k] - fp.b_h;
    f(k, s[0] - (fp.ea * ih + fp.b_t), Eigen::Vector2d(s[1], s[2]), ih);
  }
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
