// Projection of reference points with the factored Jacobian (DSO TPAMI 2018, sec. IV-A),
// and the frontend-to-graph tangent conversion (DESIGN.md, "Conventions").
#include "dvio/frontend/photometric_residual.h"

namespace dvio {

bool ProjectReferencePoint(const PinholeCamera& cam, const SE3& T_cur_ref,
                           const Eigen::Vector3d& ray_ref, double idepth, Eigen::Vector2d* u_cur,
                           Matrix26* d_u_d_xi, Eigen::Vector2d* d_u_d_idepth) {
  // X~ = R x_ref + rho p = rho X_cur.
  const Eigen::Vector3d X = T_cur_ref.rotation() * ray_ref + idepth * T_cur_ref.translation();
  if (!(X.z() > 1e-9)) return false;
  const double iz = 1.0 / X.z();
  const double mx = X.x() * iz, my = X.y() * iz;
  *u_cur = Eigen::Vector2d(cam.fx() * mx + cam.cx(), cam.fy() * my + cam.cy());
  if (d_u_d_xi || d_u_d_idepth) {
    // d u / d X~ (2x3).
    Eigen::Matrix<double, 2, 3> d_u_d_X;
    d_u_d_X << cam.fx() * iz, 0.0, -cam.fx() * mx * iz, 0.0, cam.fy() * iz, -cam.fy() * my * iz;
    if (d_u_d_xi) {
      // d X~ / d xi = rho [-[X_cur]x, I] = [-[X~]x, rho I]  (3x6).
      Eigen::Matrix<double, 3, 6> d_X_d_xi;
      d_X_d_xi.leftCols<3>() = -SO3::Hat(X);
      d_X_d_xi.rightCols<3>() = idepth * Eigen::Matrix3d::Identity();
      *d_u_d_xi = d_u_d_X * d_X_d_xi;
    }
    if (d_u_d_idepth) *d_u_d_idepth = d_u_d_X * T_cur_ref.translation();
  }
  return true;
}

Matrix6d LeftFromRight(const SE3& T) { return T.Adj(); }

Matrix6d InformationRightOfCurRef(const SE3& T_cur_ref, const Matrix6d& information_left) {
  const Matrix6d M = LeftFromRight(T_cur_ref);
  return M.transpose() * information_left * M;
}

Matrix6d InformationRightOfRefCur(const SE3& T_cur_ref, const Matrix6d& information_left) {
  // T_cur_ref = T_ref_cur^-1: a right perturbation xi_r of T_ref_cur is the left
  // perturbation -xi_r of T_cur_ref (first order), i.e. xi_l = -xi_r.
  (void)T_cur_ref;
  return information_left;
}

}  // namespace dvio
