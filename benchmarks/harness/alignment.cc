// Umeyama (PAMI 1991, eq. 34-43) and 4-DoF yaw alignment; see alignment.h.
#include "dvio/benchmarks/harness/alignment.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace dvio {

AlignMode ParseAlignMode(const std::string& name) {
  if (name == "none") return AlignMode::kNone;
  if (name == "se3" || name == "SE3") return AlignMode::kSe3;
  if (name == "sim3" || name == "Sim3") return AlignMode::kSim3;
  if (name == "posyaw" || name == "4dof") return AlignMode::kPosYaw;
  throw std::invalid_argument("unknown alignment '" + name + "' (none, se3, sim3, posyaw)");
}

const char* AlignModeName(AlignMode mode) {
  switch (mode) {
    case AlignMode::kNone:
      return "none";
    case AlignMode::kSe3:
      return "se3";
    case AlignMode::kSim3:
      return "sim3";
    case AlignMode::kPosYaw:
      return "posyaw";
  }
  return "unknown";
}

Alignment AlignPositions(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                         AlignMode mode, int num_points) {
  if (est.size() != gt.size()) throw std::invalid_argument("AlignPositions: size mismatch");
  Alignment alignment;
  if (mode == AlignMode::kNone) return alignment;
  const size_t n = num_points < 0 ? est.size() : std::min(est.size(), static_cast<size_t>(num_points));
  const size_t needed = mode == AlignMode::kPosYaw ? 2 : 3;
  if (n < needed) {
    throw std::invalid_argument(std::string("alignment ") + AlignModeName(mode) + " needs at least " +
                                std::to_string(needed) + " associated poses, got " + std::to_string(n));
  }
  // Means and centered covariance Sigma = 1/n sum (y - mu_y)(x - mu_x)^T (Umeyama eq. 38).
  Eigen::Vector3d mu_x = Eigen::Vector3d::Zero(), mu_y = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    mu_x += est[i];
    mu_y += gt[i];
  }
  mu_x /= static_cast<double>(n);
  mu_y /= static_cast<double>(n);
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double var_x = 0.0;  // sigma_x^2 (eq. 36)
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d dx = est[i] - mu_x;
    sigma += (gt[i] - mu_y) * dx.transpose();
    var_x += dx.squaredNorm();
  }
  sigma /= static_cast<double>(n);
  var_x /= static_cast<double>(n);
  if (var_x <= 0.0) throw std::invalid_argument("alignment: estimate positions are all identical");

  Eigen::Matrix3d R;
  if (mode == AlignMode::kPosYaw) {
    // max_theta sum dy^T Rz(theta) dx -> theta = atan2(S_xy - S_yx, S_xx + S_yy) with
    // S = sigma (rows: gt, cols: est).
    const double theta = std::atan2(sigma(1, 0) - sigma(0, 1), sigma(0, 0) + sigma(1, 1));
    R = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  } else {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;  // eq. 39
    R = svd.matrixU() * S * svd.matrixV().transpose();                                      // eq. 40
    if (mode == AlignMode::kSim3) {
      alignment.scale = (svd.singularValues().asDiagonal() * S).trace() / var_x;  // eq. 42
    }
  }
  const Eigen::Vector3d t = mu_y - alignment.scale * R * mu_x;  // eq. 41
  alignment.T_gt_est = SE3(SO3::FromMatrix(R), t);
  return alignment;
}

}  // namespace dvio
