// Gaussian noise models as square-root information S (S^T S = Sigma^-1): a factor's
// unwhitened residual r becomes the whitened S r, whose squared norm is the Mahalanobis
// distance. Isotropic and diagonal models are stored as scale vectors (no matrix product).
#pragma once

#include <Eigen/Core>
#include <string>

namespace dvio {

class NoiseModel {
 public:
  enum class Kind { kIsotropic, kDiagonal, kFull };

  // sigma > 0 in the residual's units.
  static NoiseModel Isotropic(int dim, double sigma);
  // sigmas(i) > 0.
  static NoiseModel Diagonal(const Eigen::VectorXd& sigmas);
  // Symmetric positive definite; throws std::invalid_argument (naming the smallest
  // eigenvalue) otherwise. S is the upper Cholesky factor of the information.
  static NoiseModel FromCovariance(const Eigen::MatrixXd& covariance);
  static NoiseModel FromInformation(const Eigen::MatrixXd& information);
  // Any square, invertible S with S^T S = information.
  static NoiseModel FromSqrtInformation(const Eigen::MatrixXd& sqrt_information);
  // Unit noise (whitening is the identity).
  static NoiseModel Unit(int dim) { return Isotropic(dim, 1.0); }

  int dim() const { return dim_; }
  Kind kind() const { return kind_; }

  // r <- S r, for a residual of dim() rows.
  void WhitenInPlace(double* residual) const;
  // J <- S J, for a column-major dim() x cols block.
  void WhitenJacobianInPlace(double* jacobian, int cols) const;

  Eigen::MatrixXd sqrt_information() const;
  Eigen::MatrixXd information() const;
  Eigen::MatrixXd covariance() const;
  std::string ToString() const;

 private:
  NoiseModel() = default;
  Kind kind_ = Kind::kIsotropic;
  int dim_ = 0;
  Eigen::VectorXd scales_;      // 1 / sigma (isotropic: one value repeated)
  Eigen::MatrixXd sqrt_info_;   // kFull only
};

}  // namespace dvio
