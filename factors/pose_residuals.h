// Residuals of poses against measured poses in the optimizer's tangent coordinates
// (graph/conventions.h), with their analytic Jacobians. They are the building blocks of
// PriorFactor and BetweenFactor; the derivations are in pose_residuals.cc.
#pragma once

#include <Eigen/Core>

#include "dvio/graph/se2.h"
#include "dvio/graph/se3.h"

namespace dvio {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// r = measured.Local(T) = [Log(R_m^T R), R_m^T (p - p_m)].
Vector6d PosePriorResidual(const SE3& measured, const SE3& T, Matrix6d* d_res_d_T);
Eigen::Vector3d PosePriorResidual(const SE2& measured, const SE2& T, Eigen::Matrix3d* d_res_d_T);

// r = measured_i_j.Local(T_w_i^-1 T_w_j):
//   [Log(R_m^T R_i^T R_j), R_m^T (R_i^T (p_j - p_i) - p_m)].
Vector6d PoseBetweenResidual(const SE3& measured_i_j, const SE3& T_w_i, const SE3& T_w_j,
                             Matrix6d* d_res_d_T_w_i, Matrix6d* d_res_d_T_w_j);
Eigen::Vector3d PoseBetweenResidual(const SE2& measured_i_j, const SE2& T_w_i, const SE2& T_w_j,
                                    Eigen::Matrix3d* d_res_d_T_w_i,
                                    Eigen::Matrix3d* d_res_d_T_w_j);

}  // namespace dvio
