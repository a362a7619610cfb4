// RelativePoseFactor: the dense-tracking measurement of PAPER.md eq. 14-15, corrected.
//
// The coarse tracker (eq. 12-13) aligns the current frame against its reference keyframe
// and returns the CAMERA relative pose T_hat_ref_cur (maps cur-camera coordinates into
// ref-camera coordinates) together with its Gauss-Newton Hessian at convergence. The factor
// acts on BODY (IMU) poses through the camera-IMU extrinsic T_b_c:
//   T_w_c = T_w_b T_b_c,   T_ref_cur = T_w_c_ref^-1 T_w_c_cur,
//   r = T_hat_ref_cur.Local(T_ref_cur) = [Log(R_hat^T R_ref_cur), R_hat^T (p_ref_cur - p_hat)]
// i.e. the paper's `Log(T_hat^-1 T_w_ref^-1 T_w_c)` written in dvio's tangent coordinates
// (graph/conventions.h: rotation first, translation in the measured frame), with the
// translation sign of eq. 14 corrected (R_ref^T (p_c - p_ref) is the relative translation)
// and without the paper's zero rows for velocity and bias, which carry nothing.
//
// Information: `information` must be expressed in the same tangent coordinates, i.e. the
// tracker's Hessian w.r.t. a right perturbation T_hat_ref_cur <- T_hat_ref_cur (+) delta,
// delta = [dtheta, dp] (a tracker that uses another increment converts at the boundary).
// A photometric Hessian sums correlated pixel residuals and is overconfident, so the factor
// uses  information_scale * H_tracker  (RelativePoseOptions::information_scale, documented
// there). Non-finite or non-positive-definite information is rejected with an
// std::invalid_argument naming the smallest eigenvalue; RegularizeInformation() is the
// logged recovery the backend uses instead.
//
// Jacobians: with the body retraction R <- R Exp(a), p <- p + R d, the camera pose moves by
// the camera-tangent increment  [R_b_c^T a;  R_b_c^T (d - [p_b_c]x a)]  (exact at a = d = 0),
// so d r / d body = d r / d camera * M(T_b_c) with the between-pose Jacobians of
// factors/pose_residuals.h.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "dvio/config/options.h"
#include "dvio/factors/pose_residuals.h"
#include "dvio/graph/factor.h"

namespace dvio {

struct RelativePoseOptions {
  // Multiplies the tracker's Hessian to give the factor's information [dimensionless].
  // 1.0 trusts the tracker's Hessian as is (correct for a simulated tracker whose noise is
  // exactly N(0, H^-1)); real photometric Hessians need a value < 1 (correlated pixels).
  double information_scale = 1.0;
  // RegularizeInformation: eigenvalues below this floor are raised to it
  // [same units as the information: 1/rad^2 and 1/m^2].
  double min_eigenvalue = 1e-9;

  template <typename V>
  void VisitFields(V& v) {
    v("information_scale", information_scale, "-", "multiplies the tracker's Hessian", opt::Above(0));
    v("min_eigenvalue", min_eigenvalue, "information units", "eigenvalue floor of the information", opt::Min(0));
  }
};

// Camera-tangent increment produced by a body-tangent increment at the same instant:
// delta_c = CameraFromBodyTangent(T_b_c) * delta_b (6x6, [dtheta, dp] order).
Matrix6d CameraFromBodyTangent(const SE3& T_b_c);

// Symmetrizes `information`, and if it has a non-finite entry returns false; else raises
// eigenvalues below `min_eigenvalue` to it (a direction with no information gets the floor)
// and returns true. `num_raised` (optional) receives how many eigenvalues were raised.
bool RegularizeInformation(const Matrix6d& information, double min_eigenvalue,
                           Matrix6d* regularized, int* num_raised = nullptr);

class RelativePoseFactor final : public SizedFactor<6, SE3, SE3> {
 public:
  // key_ref, key_cur: body poses T_w_b of the reference keyframe and of the current frame.
  // information: 6x6 symmetric positive definite, already scaled (see the file comment).
  RelativePoseFactor(Key key_ref, Key key_cur, const SE3& T_hat_ref_cur,
                     const Matrix6d& information, const SE3& T_b_c,
                     std::shared_ptr<const RobustKernel> kernel = nullptr);

  // From the tracker's raw Hessian: information = options.information_scale * H_tracker.
  static std::shared_ptr<RelativePoseFactor> FromTracker(
      Key key_ref, Key key_cur, const SE3& T_hat_ref_cur, const Matrix6d& H_tracker,
      const SE3& T_b_c, const RelativePoseOptions& options = {},
      std::shared_ptr<const RobustKernel> kernel = nullptr);

  Residual Evaluate(const SE3& T_w_b_ref, const SE3& T_w_b_cur, Jacobian<SE3>* d_res_d_T_w_b_ref,
                    Jacobian<SE3>* d_res_d_T_w_b_cur) const override;

  std::string Name() const override { return "RelativePoseFactor"; }
  const SE3& measured() const { return T_hat_ref_cur_; }
  const SE3& T_b_c() const { return T_b_c_; }

 private:
  SE3 T_hat_ref_cur_;
  SE3 T_b_c_;
  Matrix6d d_cam_d_body_;  // CameraFromBodyTangent(T_b_c_)
};

}  // namespace dvio
