// ImuFactor and BiasRandomWalkFactor: the IMU terms of a visual-inertial factor graph.
//
// ImuFactor (pose_i, vel_i, pose_j, vel_j, bias_i), 9-dim residual [r_R, r_v, r_p]
// (Forster et al. T-RO 2017, eq. 45; PAPER.md's corrected eq. 10):
//   r_R = Log( (dR_hat Exp(J_R^g db_g))^T R_i^T R_j )
//   r_v = R_i^T (v_j - v_i - g dt) - (dv_hat + J_v^g db_g + J_v^a db_a)
//   r_p = R_i^T (p_j - p_i - v_i dt - g dt^2 / 2) - (dp_hat + J_p^g db_g + J_p^a db_a)
// with db = b_i - b_lin (first-order bias correction, eq. 44) and covariance the
// preintegrated 9x9 of imu_preintegration.h. Jacobians exact (Forster appendix C, eq.
// 71-81, redone for dvio's retraction R <- R Exp(dtheta), p <- p + R dp, v <- v + dv; this
// includes the factors PAPER.md's eq. 11 drops: dt in d r_p / d v_i and Jr^-1(r_R)).
//
// BiasRandomWalkFactor (bias_i, bias_j), 6-dim residual b_j - b_i in order [gyro, accel],
// covariance diag(sigma_bg^2 dt, sigma_ba^2 dt) from the random-walk densities.
//
// Why two factors and not one 15-dim factor: in Forster's model the preintegration noise
// and the bias random walk are independent (the 15x15 covariance is block diagonal), so
// the split is exact, not an approximation; it keeps the 9x27 dense block of ImuFactor
// free of the bias_j column, lets a user fix or share biases (one bias for a whole window,
// as VI-DSO does) without a different IMU factor, and each factor is checked on its own.
//
// Re-integration: Evaluate is const and uses the first-order correction; between
// iterations the owner calls Reintegrated(bias) which returns a new factor (with the new
// covariance) when the bias moved past ImuParams' thresholds, else nullptr.
#pragma once

#include <memory>
#include <string>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/graph/factor.h"

namespace dvio {

class ImuFactor final : public SizedFactor<9, SE3, Eigen::Vector3d, SE3, Eigen::Vector3d, ImuBias> {
 public:
  ImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i, ImuPreintegration pim,
            std::shared_ptr<const RobustKernel> kernel = nullptr);

  Residual Evaluate(const SE3& T_w_i, const Eigen::Vector3d& v_i, const SE3& T_w_j,
                    const Eigen::Vector3d& v_j, const ImuBias& bias_i, Jacobian<SE3>* d_res_d_pose_i,
                    Jacobian<Eigen::Vector3d>* d_res_d_vel_i, Jacobian<SE3>* d_res_d_pose_j,
                    Jacobian<Eigen::Vector3d>* d_res_d_vel_j,
                    Jacobian<ImuBias>* d_res_d_bias_i) const override;

  std::string Name() const override { return "ImuFactor"; }
  // The keys by role (the constructor's order).
  Key pose_i_key() const { return keys()[0]; }
  Key velocity_i_key() const { return keys()[1]; }
  Key pose_j_key() const { return keys()[2]; }
  Key velocity_j_key() const { return keys()[3]; }
  Key bias_key() const { return keys()[4]; }
  const ImuPreintegration& preintegration() const { return pim_; }
  const Eigen::Vector3d& gravity_w() const { return pim_.params().gravity_w; }

  // A re-integrated copy if `bias` is past the thresholds, else nullptr.
  std::unique_ptr<ImuFactor> Reintegrated(const ImuBias& bias) const;

 private:
  ImuPreintegration pim_;
  Eigen::Matrix3d d_R_d_bg_;  // cached pim_.d_R_d_bg()
};

class BiasRandomWalkFactor final : public SizedFactor<6, ImuBias, ImuBias> {
 public:
  // dt_s > 0: interval [s]; densities (with random_walk_inflation) from params.
  BiasRandomWalkFactor(Key bias_i, Key bias_j, double dt_s, const ImuParams& params,
                       std::shared_ptr<const RobustKernel> kernel = nullptr);

  Residual Evaluate(const ImuBias& b_i, const ImuBias& b_j, Jacobian<ImuBias>* d_res_d_b_i,
                    Jacobian<ImuBias>* d_res_d_b_j) const override;
  std::string Name() const override { return "BiasRandomWalkFactor"; }

  static NoiseModel RandomWalkNoise(double dt_s, const ImuParams& params);
};

}  // namespace dvio
