// Dense-tracking relative-pose factor (PAPER.md eq. 14-15, corrected); see the header.
#include "dvio/factors/relative_pose_factor.h"

#include <Eigen/Eigenvalues>
#include <sstream>
#include <stdexcept>

namespace dvio {
namespace {

NoiseModel CheckedInformation(const Matrix6d& information) {
  if (!information.allFinite()) {
    throw std::invalid_argument("RelativePoseFactor: information has a non-finite entry");
  }
  if ((information - information.transpose()).cwiseAbs().maxCoeff() >
      1e-9 * std::max(1.0, information.cwiseAbs().maxCoeff())) {
    throw std::invalid_argument("RelativePoseFactor: information is not symmetric");
  }
  const Matrix6d sym = 0.5 * (information + information.transpose());
  const double min_eig = Eigen::SelfAdjointEigenSolver<Matrix6d>(sym).eigenvalues()(0);
  if (!(min_eig > 0.0)) {
    std::ostringstream os;
    os << "RelativePoseFactor: information is not positive definite (smallest eigenvalue "
       << min_eig << "); use RegularizeInformation or drop the measurement";
    throw std::invalid_argument(os.str());
  }
  return NoiseModel::FromInformation(sym);
}

}  // namespace

Matrix6d CameraFromBodyTangent(const SE3& T_b_c) {
  const Eigen::Matrix3d R_c_b = T_b_c.rotation().inverse().matrix();
  Matrix6d M = Matrix6d::Zero();
  M.topLeftCorner<3, 3>() = R_c_b;
  M.bottomLeftCorner<3, 3>() = -R_c_b * SO3::Hat(T_b_c.translation());
  M.bottomRightCorner<3, 3>() = R_c_b;
  return M;
}

bool RegularizeInformation(const Matrix6d& information, double min_eigenvalue,
                           Matrix6d* regularized, int* num_raised) {
  if (num_raised) *num_raised = 0;
  if (!information.allFinite()) return false;
  const Matrix6d sym = 0.5 * (information + information.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(sym);
  Eigen::Matrix<double, 6, 1> lambda = eig.eigenvalues();
  int raised = 0;
  for (int i = 0; i < 6; ++i) {
    if (!(lambda(i) >= min_eigenvalue)) {
      lambda(i) = min_eigenvalue;
      ++raised;
    }
  }
  *regularized = eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
  *regularized = 0.5 * (*regularized + regularized->transpose());
  if (num_raised) *num_raised = raised;
  return true;
}

RelativePoseFactor::RelativePoseFactor(Key key_ref, Key key_cur, const SE3& T_hat_ref_cur,
                                       const Matrix6d& information, const SE3& T_b_c,
                                       std::shared_ptr<const RobustKernel> kernel)
    : SizedFactor({key_ref, key_cur}, CheckedInformation(information), std::move(kernel)),
      T_hat_ref_cur_(T_hat_ref_cur),
      T_b_c_(T_b_c),
      d_cam_d_body_(CameraFromBodyTangent(T_b_c)) {
  if (key_ref == key_cur) {
    throw std::invalid_argument("RelativePoseFactor: reference and current key are both " +
                                key_ref.ToString());
  }
}

std::shared_ptr<RelativePoseFactor> RelativePoseFactor::FromTracker(
    Key key_ref, Key key_cur, const SE3& T_hat_ref_cur, const Matrix6d& H_tracker, const SE3& T_b_c,
    const RelativePoseOptions& options, std::shared_ptr<const RobustKernel> kernel) {
  if (!(options.information_scale > 0.0)) {
    throw std::invalid_argument("RelativePoseFactor: information_scale must be > 0");
  }
  return std::make_shared<RelativePoseFactor>(key_ref, key_cur, T_hat_ref_cur,
                                              options.information_scale * H_tracker, T_b_c,
                                              std::move(kernel));
}

RelativePoseFactor::Residual RelativePoseFactor::Evaluate(const SE3& T_w_b_ref,
                                                          const SE3& T_w_b_cur,
                                                          Jacobian<SE3>* d_res_d_T_w_b_ref,
                                                          Jacobian<SE3>* d_res_d_T_w_b_cur) const {
  const SE3 T_w_c_ref = T_w_b_ref * T_b_c_;
  const SE3 T_w_c_cur = T_w_b_cur * T_b_c_;
  Matrix6d d_res_d_c_ref, d_res_d_c_cur;
  const Vector6d r = PoseBetweenResidual(T_hat_ref_cur_, T_w_c_ref, T_w_c_cur,
                                         d_res_d_T_w_b_ref ? &d_res_d_c_ref : nullptr,
                                         d_res_d_T_w_b_cur ? &d_res_d_c_cur : nullptr);
  if (d_res_d_T_w_b_ref) *d_res_d_T_w_b_ref = d_res_d_c_ref * d_cam_d_body_;
  if (d_res_d_T_w_b_cur) *d_res_d_T_w_b_cur = d_res_d_c_cur * d_cam_d_body_;
  return r;
}

}  // namespace dvio
