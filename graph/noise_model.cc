#include "dvio/graph/noise_model.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dvio {
namespace {

// The smallest eigenvalue of a symmetric M (the positive-definiteness check only; no output
// is computed from it). Up to kStackEigenDim rows the solver works in stack storage: the
// factors' noise models (IMU 15, relative pose and bias 6) are built per frame, and the
// heap solver cost ~4 allocations per check.
constexpr int kStackEigenDim = 16;
double SmallestEigenvalue(const Eigen::MatrixXd& M) {
  if (M.rows() <= kStackEigenDim) {
    using Stack = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kStackEigenDim, kStackEigenDim>;
    const Stack m = M;
    Eigen::SelfAdjointEigenSolver<Stack> eig(m, Eigen::EigenvaluesOnly);
    return eig.eigenvalues().minCoeff();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M, Eigen::EigenvaluesOnly);
  return eig.eigenvalues().minCoeff();
}

void RequireSymmetricPositiveDefinite(const Eigen::MatrixXd& M, const char* what) {
  if (M.rows() != M.cols() || M.rows() == 0) {
    throw std::invalid_argument(std::string("NoiseModel: ") + what + " must be square, non-empty");
  }
  if (!M.allFinite()) throw std::invalid_argument(std::string("NoiseModel: ") + what + " has NaN/inf");
  const double asym = (M - M.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9 * std::max(1.0, M.cwiseAbs().maxCoeff())) {
    throw std::invalid_argument(std::string("NoiseModel: ") + what + " is not symmetric");
  }
  const double min_ev = SmallestEigenvalue(M);
  if (!(min_ev > 0.0)) {
    std::ostringstream os;
    os << "NoiseModel: " << what << " is not positive definite (smallest eigenvalue " << min_ev
       << ")";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

NoiseModel NoiseModel::Isotropic(int dim, double sigma) {
  if (dim <= 0 || !(sigma > 0.0) || !std::isfinite(sigma)) {
    throw std::invalid_argument("NoiseModel::Isotropic: need dim > 0 and finite sigma > 0");
  }
  NoiseModel m;
  m.kind_ = Kind::kIsotropic;
  m.dim_ = dim;
  m.scales_ = Eigen::VectorXd::Constant(dim, 1.0 / sigma);
  return m;
}

NoiseModel NoiseModel::Diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() == 0 || !sigmas.allFinite() || !(sigmas.minCoeff() > 0.0)) {
    throw std::invalid_argument("NoiseModel::Diagonal: sigmas must be finite and > 0");
  }
  NoiseModel m;
  m.kind_ = Kind::kDiagonal;
  m.dim_ = static_cast<int>(sigmas.size());
  m.scales_ = sigmas.cwiseInverse();
  return m;
}

NoiseModel NoiseModel::FromInformation(const Eigen::MatrixXd& information) {
  RequireSymmetricPositiveDefinite(information, "information");
  const Eigen::MatrixXd sym = 0.5 * (information + information.transpose());
  Eigen::LLT<Eigen::MatrixXd> llt(sym);
  NoiseModel m;
  m.kind_ = Kind::kFull;
  m.dim_ = static_cast<int>(information.rows());
  m.sqrt_info_ = llt.matrixU();  // U^T U = information
  return m;
}

NoiseModel NoiseModel::FromCovariance(const Eigen::MatrixXd& covariance) {
  RequireSymmetricPositiveDefinite(covariance, "covariance");
  const Eigen::MatrixXd sym = 0.5 * (covariance + covariance.transpose());
  return FromInformation(sym.inverse());
}

NoiseModel NoiseModel::FromSqrtInformation(const Eigen::MatrixXd& sqrt_information) {
  if (sqrt_information.rows() != sqrt_information.cols() || sqrt_information.rows() == 0 ||
      !sqrt_information.allFinite()) {
    throw std::invalid_argument("NoiseModel::FromSqrtInformation: need a finite square matrix");
  }
  NoiseModel m;
  m.kind_ = Kind::kFull;
  m.dim_ = static_cast<int>(sqrt_information.rows());
  m.sqrt_info_ = sqrt_information;
  return m;
}

// The full case multiplies through a stack buffer (up to kStackDim rows): the backend whitens
// every factor's residual and Jacobian on every linearization, and `(S * J).eval()` was a heap
// temporary each time (~80 allocations per frame in vio mode).
namespace {
constexpr int kStackDim = 64;
using StackVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kStackDim, 1>;
}  // namespace

void NoiseModel::WhitenInPlace(double* residual) const {
  Eigen::Map<Eigen::VectorXd> r(residual, dim_);
  if (kind_ != Kind::kFull) {
    r.array() *= scales_.array();
  } else if (dim_ <= kStackDim) {
    StackVector tmp(dim_);
    tmp.noalias() = sqrt_info_ * r;
    r = tmp;
  } else {
    r = (sqrt_info_ * r).eval();
  }
}

void NoiseModel::WhitenJacobianInPlace(double* jacobian, int cols) const {
  Eigen::Map<Eigen::MatrixXd> J(jacobian, dim_, cols);
  if (kind_ != Kind::kFull) {
    J = scales_.asDiagonal() * J;
  } else if (dim_ <= kStackDim) {
    StackVector tmp(dim_);
    for (int c = 0; c < cols; ++c) {
      tmp.noalias() = sqrt_info_ * J.col(c);
      J.col(c) = tmp;
    }
  } else {
    J = (sqrt_info_ * J).eval();
  }
}

Eigen::MatrixXd NoiseModel::sqrt_information() const {
  if (kind_ == Kind::kFull) return sqrt_info_;
  return scales_.asDiagonal();
}

Eigen::MatrixXd NoiseModel::information() const {
  const Eigen::MatrixXd S = sqrt_information();
  return S.transpose() * S;
}

Eigen::MatrixXd NoiseModel::covariance() const { return information().inverse(); }

std::string NoiseModel::ToString() const {
  std::ostringstream os;
  switch (kind_) {
    case Kind::kIsotropic: os << "Isotropic(dim=" << dim_ << ", sigma=" << 1.0 / scales_(0) << ")"; break;
    case Kind::kDiagonal: os << "Diagonal(sigmas=" << scales_.cwiseInverse().transpose() << ")"; break;
    case Kind::kFull: os << "Full(dim=" << dim_ << ")"; break;
  }
  return os.str();
}

}  // namespace dvio
