// ImuFactor residual and Jacobians (Forster et al. T-RO 2017, eq. 45 and appendix C) and
// the bias random walk (eq. 40); see imu_factor.h.
#include "dvio/factors/imu_factor.h"

#include <cmath>
#include <stdexcept>

namespace dvio {
namespace {
Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}
}  // namespace

ImuFactor::ImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i, ImuPreintegration pim,
                     std::shared_ptr<const RobustKernel> kernel)
    : SizedFactor({pose_i, vel_i, pose_j, vel_j, bias_i}, NoiseModel::FromCovariance(pim.covariance()),
                  std::move(kernel)),
      pim_(std::move(pim)),
      d_R_d_bg_(pim_.d_R_d_bg()) {}

ImuFactor::Residual ImuFactor::Evaluate(const SE3& T_w_i, const Eigen::Vector3d& v_i, const SE3& T_w_j,
                                        const Eigen::Vector3d& v_j, const ImuBias& bias_i,
                                        Jacobian<SE3>* d_res_d_pose_i,
                                        Jacobian<Eigen::Vector3d>* d_res_d_vel_i,
                                        Jacobian<SE3>* d_res_d_pose_j,
                                        Jacobian<Eigen::Vector3d>* d_res_d_vel_j,
                                        Jacobian<ImuBias>* d_res_d_bias_i) const {
  const double dt = pim_.dt();
  const Eigen::Vector3d& g = pim_.params().gravity_w;
  const Eigen::Matrix3d R_i = T_w_i.rotation().matrix();
  const Eigen::Matrix3d R_j = T_w_j.rotation().matrix();
  const Eigen::Matrix3d Rt_i = R_i.transpose();
  const Eigen::Vector3d dbg = bias_i.gyro - pim_.bias_lin().gyro;
  const Eigen::Vector3d dba = bias_i.accel - pim_.bias_lin().accel;

  // Eq. 44: first-order bias correction.
  const Eigen::Vector3d phi_b = d_R_d_bg_ * dbg;
  Eigen::Matrix3d Exp_b, Jr_b;
  ExpAndRightJacobian(phi_b, &Exp_b, &Jr_b);
  const Eigen::Matrix3d dR_c = pim_.delta_R_matrix() * Exp_b;
  const Eigen::Vector3d dv_c = pim_.delta_v() + pim_.d_v_d_bg() * dbg + pim_.d_v_d_ba() * dba;
  const Eigen::Vector3d dp_c = pim_.delta_p() + pim_.d_p_d_bg() * dbg + pim_.d_p_d_ba() * dba;

  // Eq. 45.
  const Eigen::Matrix3d E = dR_c.transpose() * Rt_i * R_j;
  const Eigen::Vector3d r_R = SO3::FromMatrix(E).Log();
  const Eigen::Vector3d y = Rt_i * (v_j - v_i - g * dt);
  const Eigen::Vector3d z = Rt_i * (T_w_j.translation() - T_w_i.translation() - v_i * dt - 0.5 * g * dt * dt);
  Residual r;
  r << r_R, y - dv_c, z - dp_c;

  if (!(d_res_d_pose_i || d_res_d_vel_i || d_res_d_pose_j || d_res_d_vel_j || d_res_d_bias_i)) return r;
  const Eigen::Matrix3d Jr_inv = SO3::RightJacobianInverse(r_R);
  const Eigen::Matrix3d Rij = Rt_i * R_j;  // R_i^T R_j
  if (d_res_d_pose_i) {
    // R_i <- R_i Exp(d): E <- E Exp(-E^T dR_c^T d) = E Exp(-R_j^T R_i d).
    auto& J = *d_res_d_pose_i;
    J.setZero();
    J.block<3, 3>(0, 0) = -Jr_inv * Rij.transpose();
    J.block<3, 3>(3, 0) = Skew(y);   // d (R_i^T x) / d theta_i = [R_i^T x]x
    J.block<3, 3>(6, 0) = Skew(z);
    J.block<3, 3>(6, 3) = -Eigen::Matrix3d::Identity();  // p_i <- p_i + R_i dp
  }
  if (d_res_d_vel_i) {
    auto& J = *d_res_d_vel_i;
    J.setZero();
    J.block<3, 3>(3, 0) = -Rt_i;
    J.block<3, 3>(6, 0) = -dt * Rt_i;
  }
  if (d_res_d_pose_j) {
    auto& J = *d_res_d_pose_j;
    J.setZero();
    J.block<3, 3>(0, 0) = Jr_inv;
    J.block<3, 3>(6, 3) = Rij;  // p_j <- p_j + R_j dp
  }
  if (d_res_d_vel_j) {
    auto& J = *d_res_d_vel_j;
    J.setZero();
    J.block<3, 3>(3, 0) = Rt_i;
  }
  if (d_res_d_bias_i) {
    // dR_c = dR_hat Exp(J_R db_g): db_g <- db_g + e gives dR_c Exp(Jr(phi_b) J_R e)
    // (Forster eq. 80).
    auto& J = *d_res_d_bias_i;
    J.setZero();
    J.block<3, 3>(0, 0) = -Jr_inv * E.transpose() * Jr_b * d_R_d_bg_;
    J.block<3, 3>(3, 0) = -pim_.d_v_d_bg();
    J.block<3, 3>(3, 3) = -pim_.d_v_d_ba();
    J.block<3, 3>(6, 0) = -pim_.d_p_d_bg();
    J.block<3, 3>(6, 3) = -pim_.d_p_d_ba();
  }
  return r;
}

std::unique_ptr<ImuFactor> ImuFactor::Reintegrated(const ImuBias& bias) const {
  if (!pim_.BiasPastThreshold(bias)) return nullptr;
  ImuPreintegration pim = pim_;
  pim.Reintegrate(bias);
  return std::make_unique<ImuFactor>(pose_i_key(), velocity_i_key(), pose_j_key(),
                                     velocity_j_key(), bias_key(), std::move(pim),
                                     shared_robust_kernel());
}

NoiseModel BiasRandomWalkFactor::RandomWalkNoise(double dt_s, const ImuParams& params) {
  if (!(std::isfinite(dt_s) && dt_s > 0.0)) {
    throw std::invalid_argument("BiasRandomWalkFactor: interval must be > 0 s, got " + std::to_string(dt_s));
  }
  const double k = params.random_walk_inflation * std::sqrt(dt_s);
  Eigen::VectorXd sigmas(6);
  sigmas << Eigen::Vector3d::Constant(params.gyro_random_walk * k),
      Eigen::Vector3d::Constant(params.accel_random_walk * k);
  return NoiseModel::Diagonal(sigmas);
}

BiasRandomWalkFactor::BiasRandomWalkFactor(Key bias_i, Key bias_j, double dt_s, const ImuParams& params,
                                           std::shared_ptr<const RobustKernel> kernel)
    : SizedFactor({bias_i, bias_j}, RandomWalkNoise(dt_s, params), std::move(kernel)) {}

BiasRandomWalkFactor::Residual BiasRandomWalkFactor::Evaluate(const ImuBias& b_i, const ImuBias& b_j,
                                                              Jacobian<ImuBias>* d_res_d_b_i,
                                                              Jacobian<ImuBias>* d_res_d_b_j) const {
  if (d_res_d_b_i) *d_res_d_b_i = -Jacobian<ImuBias>::Identity();
  if (d_res_d_b_j) d_res_d_b_j->setIdentity();
  return b_j.vector() - b_i.vector();
}

}  // namespace dvio
