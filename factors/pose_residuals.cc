// Pose prior and between residuals with right-perturbation Jacobians.
//
// With R <- R Exp(d) and p <- p + R dp (graph/conventions.h), using
// Log(Exp(phi) Exp(d)) ~= phi + Jr^-1(phi) d (Forster et al. 2017, eq. 9) and
// R Exp(d) R^T = Exp(R d):
//   phi = Log(R_m^T R_i^T R_j):  d phi/d theta_j = Jr^-1(phi),
//                                d phi/d theta_i = -Jr^-1(phi) R_j^T R_i.
//   t = R_m^T (R_i^T (p_j - p_i) - p_m), u = R_i^T (p_j - p_i):
//                                d t/d theta_i = R_m^T [u]x,  d t/d p_i = -R_m^T,
//                                d t/d p_j = R_m^T R_i^T R_j,  d t/d theta_j = 0.
#include "dvio/factors/pose_residuals.h"

namespace dvio {
namespace {
const Eigen::Matrix2d kJ2 = (Eigen::Matrix2d() << 0, -1, 1, 0).finished();
}  // namespace

Vector6d PosePriorResidual(const SE3& measured, const SE3& T, Matrix6d* d_res_d_T) {
  const SO3 R_m_inv = measured.rotation().inverse();
  const Eigen::Vector3d phi = (R_m_inv * T.rotation()).Log();
  Vector6d r;
  r.head<3>() = phi;
  r.tail<3>() = R_m_inv * (T.translation() - measured.translation());
  if (d_res_d_T) {
    d_res_d_T->setZero();
    d_res_d_T->topLeftCorner<3, 3>() = SO3::RightJacobianInverse(phi);
    d_res_d_T->bottomRightCorner<3, 3>() = (R_m_inv * T.rotation()).matrix();
  }
  return r;
}

Eigen::Vector3d PosePriorResidual(const SE2& measured, const SE2& T, Eigen::Matrix3d* d_res_d_T) {
  const Eigen::Matrix2d R_m_t = measured.rotation_matrix().transpose();
  Eigen::Vector3d r;
  r(0) = SE2::WrapAngle(T.theta() - measured.theta());
  r.tail<2>() = R_m_t * (T.translation() - measured.translation());
  if (d_res_d_T) {
    d_res_d_T->setZero();
    (*d_res_d_T)(0, 0) = 1.0;
    d_res_d_T->bottomRightCorner<2, 2>() = R_m_t * T.rotation_matrix();
  }
  return r;
}

Vector6d PoseBetweenResidual(const SE3& measured_i_j, const SE3& T_w_i, const SE3& T_w_j,
                             Matrix6d* d_res_d_T_w_i, Matrix6d* d_res_d_T_w_j) {
  const SO3 R_i_w = T_w_i.rotation().inverse();
  const SO3 R_m_inv = measured_i_j.rotation().inverse();
  const SO3 R_i_j = R_i_w * T_w_j.rotation();
  const Eigen::Vector3d phi = (R_m_inv * R_i_j).Log();
  const Eigen::Vector3d u = R_i_w * (T_w_j.translation() - T_w_i.translation());
  Vector6d r;
  r.head<3>() = phi;
  r.tail<3>() = R_m_inv * (u - measured_i_j.translation());
  if (d_res_d_T_w_i || d_res_d_T_w_j) {
    const Eigen::Matrix3d Jr_inv = SO3::RightJacobianInverse(phi);
    const Eigen::Matrix3d R_m_t = R_m_inv.matrix();
    const Eigen::Matrix3d R_ij = R_i_j.matrix();
    if (d_res_d_T_w_i) {
      d_res_d_T_w_i->setZero();
      d_res_d_T_w_i->topLeftCorner<3, 3>() = -Jr_inv * R_ij.transpose();
      d_res_d_T_w_i->bottomLeftCorner<3, 3>() = R_m_t * SO3::Hat(u);
      d_res_d_T_w_i->bottomRightCorner<3, 3>() = -R_m_t;
    }
    if (d_res_d_T_w_j) {
      d_res_d_T_w_j->setZero();
      d_res_d_T_w_j->topLeftCorner<3, 3>() = Jr_inv;
      d_res_d_T_w_j->bottomRightCorner<3, 3>() = R_m_t * R_ij;
    }
  }
  return r;
}

Eigen::Vector3d PoseBetweenResidual(const SE2& measured_i_j, const SE2& T_w_i, const SE2& T_w_j,
                                    Eigen::Matrix3d* d_res_d_T_w_i,
                                    Eigen::Matrix3d* d_res_d_T_w_j) {
  const Eigen::Matrix2d R_i_t = T_w_i.rotation_matrix().transpose();
  const Eigen::Matrix2d R_m_t = measured_i_j.rotation_matrix().transpose();
  const Eigen::Vector2d u = R_i_t * (T_w_j.translation() - T_w_i.translation());
  Eigen::Vector3d r;
  r(0) = SE2::WrapAngle(T_w_j.theta() - T_w_i.theta() - measured_i_j.theta());
  r.tail<2>() = R_m_t * (u - measured_i_j.translation());
  if (d_res_d_T_w_i) {
    d_res_d_T_w_i->setZero();
    (*d_res_d_T_w_i)(0, 0) = -1.0;
    // R_i^T -> R(-d) R_i^T: d/dd [R(-d) u] = -J u.
    d_res_d_T_w_i->block<2, 1>(1, 0) = -R_m_t * (kJ2 * u);
    d_res_d_T_w_i->bottomRightCorner<2, 2>() = -R_m_t;
  }
  if (d_res_d_T_w_j) {
    d_res_d_T_w_j->setZero();
    (*d_res_d_T_w_j)(0, 0) = 1.0;
    d_res_d_T_w_j->bottomRightCorner<2, 2>() = R_m_t * R_i_t * T_w_j.rotation_matrix();
  }
  return r;
}

}  // namespace dvio
