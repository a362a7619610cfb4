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
  if (d_u_d_xi) {
    // d u / d X~ (2x3) = [fx / z, 0, -fx mx / z; 0, fy / z, -fy my / z] times d X~ / d xi =
    // rho [-[X_cur]x, I] = [-[X~]x, rho I] (3x6), written out (q = rho / z).
    const double fx = cam.fx(), fy = cam.fy(), q = idepth * iz;
    *d_u_d_xi << -fx * mx * my, fx * (1.0 + mx * mx), -fx * my, fx * q, 0.0, -fx * q * mx,  //
        -fy * (1.0 + my * my), fy * mx * my, fy * mx, 0.0, fy * q, -fy * q * my;
  }
  if (d_u_d_idepth) {
    const Eigen::Vector3d& t = T_cur_ref.translation();
    *d_u_d_idepth = Eigen::Vector2d(cam.fx() * iz * (t.x() - mx * t.z()), cam.fy() * iz * (t.y() - my * t.z()));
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
