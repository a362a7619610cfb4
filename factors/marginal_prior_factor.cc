// First-estimate marginal prior (PAPER.md eq. 19); see the header for the maths.
#include "dvio/factors/marginal_prior_factor.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace dvio {
namespace {

// Stack buffers of EvaluateUnwhitened, for priors up to this total dimension (a window of
// 4 VIO states is 60).
constexpr int kStackDim = 96;
using StackVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kStackDim, 1>;

// d Local(from, x) / d delta at x (right perturbation of x), a d x d matrix.
Eigen::MatrixXd LocalJacobian(const Variable& from, const Variable& x) {
  return std::visit(
      [&from](const auto& value) -> Eigen::MatrixXd {
        using T = std::decay_t<decltype(value)>;
        if constexpr (std::is_same_v<T, SE3>) {
          const SE3& x0 = std::get<SE3>(from);
          const SO3 R_0_x = x0.rotation().inverse() * value.rotation();
          Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, 6);
          J.topLeftCorner(3, 3) = SO3::RightJacobianInverse(R_0_x.Log());
          J.bottomRightCorner(3, 3) = R_0_x.matrix();
          return J;
        } else if constexpr (std::is_same_v<T, SE2>) {
          const SE2& x0 = std::get<SE2>(from);
          Eigen::MatrixXd J = Eigen::MatrixXd::Identity(3, 3);
          J.bottomRightCorner(2, 2) = x0.rotation_matrix().transpose() * value.rotation_matrix();
          return J;
        } else {
          const int d = TangentDim(Variable(value));
          return Eigen::MatrixXd::Identity(d, d);
        }
      },
      x);
}

}  // namespace

MarginalPriorFactor::MarginalPriorFactor(std::vector<Key> keys, const Values& linearization_point,
                                         Eigen::MatrixXd sqrt_information, Eigen::VectorXd r0)
    : Factor(std::move(keys), NoiseModel::Unit(static_cast<int>(r0.size()))),
      S_(std::move(sqrt_information)),
      r0_(std::move(r0)) {
  int offset = 0;
  offsets_.reserve(size());
  dims_.reserve(size());
  for (Key key : this->keys()) {
    const Variable& v = linearization_point.variable(key);
    offsets_.push_back(offset);
    dims_.push_back(TangentDim(v));
    offset += dims_.back();
  }
  if (S_.cols() != offset || S_.rows() != r0_.size() || r0_.size() == 0) {
    std::ostringstream os;
    os << "MarginalPriorFactor: sqrt information is " << S_.rows() << "x" << S_.cols()
       << ", r0 has " << r0_.size() << " rows, variables have total dim " << offset;
    throw std::invalid_argument(os.str());
  }
  if (!S_.allFinite() || !r0_.allFinite()) {
    throw std::invalid_argument("MarginalPriorFactor: non-finite sqrt information or r0");
  }
  H_ = S_.transpose() * S_;
  // x0: these keys' values (Factor keeps them; linearization_point() returns them).
  FixLinearizationPoint(linearization_point);
}

std::shared_ptr<MarginalPriorFactor> MarginalPriorFactor::FromHessian(
    std::vector<Key> keys, const Values& linearization_point, const Eigen::MatrixXd& H,
    const Eigen::VectorXd& b, double rank_tolerance, double indefinite_tolerance,
    double absolute_tolerance) {
  if (H.rows() != H.cols() || H.rows() != b.size()) {
    throw std::invalid_argument("MarginalPriorFactor::FromHessian: H and b sizes differ");
  }
  if (!H.allFinite() || !b.allFinite()) {
    throw std::invalid_argument("MarginalPriorFactor::FromHessian: non-finite H or b");
  }
  const Eigen::MatrixXd sym = 0.5 * (H + H.transpose());
  // Fast path: Cholesky with every pivot well above the tolerances.
  {
    const Eigen::LLT<Eigen::MatrixXd> llt(sym);
    if (llt.info() == Eigen::Success && sym.rows() > 0) {
      Eigen::MatrixXd U = llt.matrixU();
      const Eigen::VectorXd pivots = U.diagonal().cwiseAbs2();
      const double max_diag = sym.diagonal().maxCoeff();
      if (pivots.minCoeff() > std::max(1e3 * rank_tolerance * max_diag, absolute_tolerance)) {
        Eigen::VectorXd r0 = U.transpose().triangularView<Eigen::Lower>().solve(b);
        return std::make_shared<MarginalPriorFactor>(std::move(keys), linearization_point,
                                                     std::move(U), std::move(r0));
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sym);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double max_lambda = lambda.size() > 0 ? lambda.maxCoeff() : 0.0;
  const double floor = std::max(rank_tolerance * max_lambda, absolute_tolerance);
  if (!(max_lambda > floor)) return nullptr;
  if (lambda.minCoeff() < -std::max(indefinite_tolerance * max_lambda, absolute_tolerance)) {
    std::ostringstream os;
    os << "MarginalPriorFactor::FromHessian: H is indefinite (eigenvalue " << lambda.minCoeff()
       << ", largest " << max_lambda << ")";
    throw std::invalid_argument(os.str());
  }
  std::vector<int> kept;
  for (int i = 0; i < lambda.size(); ++i) {
    if (lambda(i) > floor) kept.push_back(i);
  }
  const int m = static_cast<int>(kept.size());
  Eigen::MatrixXd S(m, H.cols());
  Eigen::VectorXd r0(m);
  for (int k = 0; k < m; ++k) {
    const double sqrt_lambda = std::sqrt(lambda(kept[k]));
    const auto u = eig.eigenvectors().col(kept[k]);
    S.row(k) = sqrt_lambda * u.transpose();
    r0(k) = u.dot(b) / sqrt_lambda;
  }
  auto factor = std::make_shared<MarginalPriorFactor>(std::move(keys), linearization_point,
                                                      std::move(S), std::move(r0));
  factor->dropped_gradient_norm_ = (b - factor->Gradient()).norm();
  return factor;
}

void MarginalPriorFactor::EvaluateUnwhitened(const Values& values, double* residual,
                                             double* const* jacobians) const {
  const int m = static_cast<int>(r0_.size());
  const int n = static_cast<int>(S_.cols());
  // dx and S dx in stack buffers for a window's priors (the residual is evaluated on every
  // linearization and cost evaluation); the same products as S_ * dx + r0_ into heap
  // temporaries, so the same numbers.
  StackVector dx_stack, sdx_stack;
  Eigen::VectorXd dx_heap, sdx_heap;
  double* dx_data = nullptr;
  double* sdx_data = nullptr;
  if (n <= kStackDim && m <= kStackDim) {
    dx_stack.resize(n);
    sdx_stack.resize(m);
    dx_data = dx_stack.data();
    sdx_data = sdx_stack.data();
  } else {
    dx_heap.resize(n);
    sdx_heap.resize(m);
    dx_data = dx_heap.data();
    sdx_data = sdx_heap.data();
  }
  for (size_t i = 0; i < keys().size(); ++i) {
    const Key key = keys()[i];
    const Variable& x = values.variable(key);
    const Variable& x0 = linearization_point().variable(key);
    if (x.index() != x0.index() || TangentDim(x) != dims_[i]) {
      throw std::invalid_argument("MarginalPriorFactor: " + key.ToString() + " holds " +
                                  TypeName(x) + ", the prior was built on " + TypeName(x0));
    }
    Local(x0, x, dx_data + offsets_[i]);
  }
  const Eigen::Map<const Eigen::VectorXd> dx(dx_data, n);
  Eigen::Map<Eigen::VectorXd> sdx(sdx_data, m);
  sdx.noalias() = S_ * dx;
  Eigen::Map<Eigen::VectorXd>(residual, m) = sdx + r0_;
  if (jacobians == nullptr) return;
  for (size_t i = 0; i < keys().size(); ++i) {
    if (jacobians[i] == nullptr) continue;
    const Key key = keys()[i];
    Eigen::Map<Eigen::MatrixXd>(jacobians[i], m, dims_[i]) =
        S_.middleCols(offsets_[i], dims_[i]) *
        LocalJacobian(linearization_point().variable(key), values.variable(key));
  }
}

}  // namespace dvio
