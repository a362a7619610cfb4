// The photometric residual of direct alignment (PAPER.md eq. 12-13; DSO TPAMI 2018, eq. 4
// with the affine brightness model of eq. 3, and its factored Jacobian, sec. IV-A).
//
// A reference point with level-l pixel u_ref and inverse depth rho (w.r.t. the reference
// camera's z = 1 ray x_ref = K^-1 [u_ref; 1]) is seen in the current frame at
//   u_cur = pi(X~),  X~ = R_cur_ref x_ref + rho p_cur_ref   (= rho X_cur; pi is scale-free).
// The residual of pattern pixel k (offset o_k, applied in both images, DSO's approximation
// that the pattern is not warped) is
//   r_k = I_cur(u_cur + o_k) - (exp(a) I_ref(u_ref + o_k) + b)
// with (a, b) the brightness of cur relative to ref. Its Jacobian factors as
//   d r_k / d xi = grad I_cur(u_cur + o_k)^T * d u_cur / d xi     (1x2 * 2x6)
// where d u_cur / d xi (2x6) and d u_cur / d rho (2x1) are shared by the whole pattern.
//
// FRONTEND TANGENT (internal): left perturbation of T_cur_ref,
//   T_cur_ref <- (Exp(dtheta), dp) * T_cur_ref,  xi = [dtheta, dp],
// i.e. X_cur <- Exp(dtheta) X_cur + dp, so d X_cur / d xi = [-[X_cur]x, I]. Convert to the
// graph convention (right perturbation, T <- T (Exp(dtheta), dp)) with LeftFromRight().
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>

#include "dvio/camera/camera_model.h"
#include "dvio/config/options.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/graph/se3.h"

namespace dvio {

// DSO's 8-pixel residual pattern ("pattern 8", a diamond of radius 2).
constexpr int kPatternSize = 8;
inline constexpr std::array<std::array<int, 2>, kPatternSize> kResidualPattern = {
    {{0, -2}, {-1, -1}, {1, -1}, {-2, 0}, {0, 0}, {2, 0}, {-1, 1}, {0, 2}}};
// Pixels the pattern reaches from its centre.
constexpr int kPatternRadius = 2;

// Which kernel the hot loops run (tracker.simd, immature.simd, ba.simd):
//  kAuto: the batched kernels (one lane per pattern pixel; on x86-64 GCC builds an AVX2 clone
//         is picked at run time, else the portable build: SSE2 on x86-64, NEON on ARM, or
//         scalar; the lanes do the same IEEE operations in the same order in every build);
//  kOff:  the original per-residual code (kept for comparison, benchmarks and tests).
enum class SimdMode { kAuto, kOff };

// Brightness of one image relative to another: I_cur ~ exp(a) I_ref + b.
struct AffineBrightness {
  double a = 0.0;
  double b = 0.0;
  // Composition: if cur ~ (a1, b1) of mid and mid ~ (a2, b2) of ref, then cur ~ of ref:
  // exp(a1) (exp(a2) I + b2) + b1.
  static AffineBrightness Compose(const AffineBrightness& cur_mid, const AffineBrightness& mid_ref) {
    return {cur_mid.a + mid_ref.a, std::exp(cur_mid.a) * mid_ref.b + cur_mid.b};
  }
  // The inverse map: I_ref = exp(-a) (I_cur - b).
  AffineBrightness Inverse() const { return {-a, -std::exp(-a) * b}; }
};

using Matrix26 = Eigen::Matrix<double, 2, 6>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Projects a reference point into the current frame (level camera `cam`). Outputs are
// optional; returns false when the point is behind the current camera (z <= 0).
bool ProjectReferencePoint(const PinholeCamera& cam, const SE3& T_cur_ref,
                           const Eigen::Vector3d& ray_ref, double idepth, Eigen::Vector2d* u_cur,
                           Matrix26* d_u_d_xi = nullptr, Eigen::Vector2d* d_u_d_idepth = nullptr);

struct PhotometricJacobian {
  Eigen::Matrix<double, 1, 6> d_res_d_xi;  // frontend left tangent [dtheta, dp]
  Eigen::Matrix<double, 1, 2> d_res_d_ab;  // [a, b]
  double d_res_d_idepth = 0.0;
};

// Samples (I, dI/dx, dI/dy) of the current image: a pyramid level (bilinear, precomputed
// gradients) or, in tests, an analytic image.
struct LevelSampler {
  const PyramidLevel& level;
  bool Inside(const Eigen::Vector2d& u, double border) const {
    return level.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), static_cast<float>(border));
  }
  Eigen::Vector3d operator()(const Eigen::Vector2d& u) const {
    return level.Interpolate(static_cast<float>(u.x()), static_cast<float>(u.y())).cast<double>();
  }
};

// r_k above for one pattern offset; ref_intensity = I_ref(u_ref + o_k). Returns false when
// the point does not project inside the image (border 1 for interpolation).
template <typename Sampler>
bool EvaluatePhotometricResidual(const Sampler& cur, const PinholeCamera& cam,
                                 const SE3& T_cur_ref, const Eigen::Vector2d& u_ref, double idepth,
                                 const Eigen::Vector2d& offset, double ref_intensity,
                                 const AffineBrightness& ab, double* residual,
                                 PhotometricJacobian* jacobian = nullptr) {
  const Eigen::Vector3d ray((u_ref.x() - cam.cx()) / cam.fx(), (u_ref.y() - cam.cy()) / cam.fy(), 1.0);
  Eigen::Vector2d u;
  Matrix26 d_u_d_xi;
  Eigen::Vector2d d_u_d_idepth;
  if (!ProjectReferencePoint(cam, T_cur_ref, ray, idepth, &u, jacobian ? &d_u_d_xi : nullptr,
                             jacobian ? &d_u_d_idepth : nullptr)) {
    return false;
  }
  const Eigen::Vector2d p = u + offset;
  if (!cur.Inside(p, 1.0)) return false;
  const Eigen::Vector3d s = cur(p);
  const double ea = std::exp(ab.a);
  *residual = s[0] - (ea * ref_intensity + ab.b);
  if (jacobian) {
    const Eigen::RowVector2d grad(s[1], s[2]);
    jacobian->d_res_d_xi = grad * d_u_d_xi;
    jacobian->d_res_d_idepth = grad * d_u_d_idepth;
    jacobian->d_res_d_ab << -ea * ref_intensity, -1.0;
  }
  return true;
}

// d xi_left / d xi_right for a pose T (both tangents [dtheta, dp]):
//   (Exp(dtheta_l), dp_l) T = T (Exp(dtheta_r), dp_r)  =>  xi_l = Adj(T) xi_r.
// A Jacobian w.r.t. the frontend tangent times this matrix is the graph-convention
// Jacobian; an information matrix converts as H_right = M^T H_left M.
Matrix6d LeftFromRight(const SE3& T);

// The frontend's step application on a pose (the tracker's and the initializer's
// retraction): T <- (Exp(dtheta), dp) T for xi = [dtheta, dp] (the frontend tangent above).
template <typename Derived>
SE3 ApplyLeftIncrement(const SE3& T, const Eigen::MatrixBase<Derived>& xi) {
  return SE3(SO3::Exp(xi.template head<3>()), xi.template segment<3>(3)) * T;
}

// Information of T_cur_ref in the frontend tangent -> information of T_cur_ref and of
// T_ref_cur = T_cur_ref^-1 in the graph convention (right perturbation).
Matrix6d InformationRightOfCurRef(const SE3& T_cur_ref, const Matrix6d& information_left);
Matrix6d InformationRightOfRefCur(const SE3& T_cur_ref, const Matrix6d& information_left);

}  // namespace dvio
