// Schur complement (schur_complement.h).
#include "dvio/solvers/schur_complement.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <set>
#include <stdexcept>

namespace dvio {

SchurResult SchurComplementDense(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, int m,
                                 double rank_tolerance) {
  const int n = static_cast<int>(H.rows()) - m;
  if (m < 0 || n < 0 || H.cols() != H.rows() || b.size() != H.rows()) {
    throw std::invalid_argument("SchurComplementDense: bad sizes");
  }
  SchurResult out;
  if (m == 0) {
    out.H = H;
    out.b = b;
    return out;
  }
  const Eigen::MatrixXd H_mm = 0.5 * (H.topLeftCorner(m, m) + H.topLeftCorner(m, m).transpose());
  // Fast path: H_mm clearly positive definite (Cholesky succeeds and its reciprocal
  // condition estimate is above 1e3 * rank_tolerance, so no eigenvalue is near the
  // pseudo-inverse's cut): the pseudo-inverse is the inverse, applied by Cholesky.
  {
    const Eigen::LLT<Eigen::MatrixXd> llt(H_mm);
    if (llt.info() == Eigen::Success) {
      if (llt.rcond() > 1e3 * rank_tolerance) {
        // gain^T = H_mm^-1 H_mk.
        const Eigen::MatrixXd gain_t = llt.solve(H.topRightCorner(m, n));
        out.H = H.bottomRightCorner(n, n) - gain_t.transpose() * H.topRightCorner(m, n);
        out.H = 0.5 * (out.H + out.H.transpose());
        out.b = b.tail(n) - gain_t.transpose() * b.head(m);
        out.eliminated_rank = m;
        return out;
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H_mm);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double max_lambda = std::max(lambda.maxCoeff(), 0.0);
  Eigen::VectorXd inv_lambda = Eigen::VectorXd::Zero(m);
  for (int i = 0; i < m; ++i) {
    if (lambda(i) > rank_tolerance * max_lambda && lambda(i) > 0.0) {
      inv_lambda(i) = 1.0 / lambda(i);
      ++out.eliminated_rank;
    }
  }
  const Eigen::MatrixXd& U = eig.eigenvectors();
  // H_km H_mm^+ = (H_km U) diag(1/lambda) U^T.
  const Eigen::MatrixXd H_km_U = H.bottomLeftCorner(n, m) * U;
  const Eigen::MatrixXd gain = H_km_U * inv_lambda.asDiagonal() * U.transpose();
  out.H = H.bottomRightCorner(n, n) - gain * H.topRightCorner(m, n);
  out.H = 0.5 * (out.H + out.H.transpose());
  out.b = b.tail(n) - gain * b.head(m);
  return out;
}

void SchurComplement(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                     const std::vector<int>& eliminate, Eigen::MatrixXd* H_reduced,
                     Eigen::VectorXd* b_reduced) {
  const int n = static_cast<int>(H.rows());
  std::vector<bool> is_e(n, false);
  for (int i : eliminate) {
    if (i < 0 || i >= n) throw std::invalid_argument("SchurComplement: index out of range");
    is_e[i] = true;
  }
  // Permute to [eliminated, kept] and use the one dense kernel.
  std::vector<int> order;
  for (int i = 0; i < n; ++i)
    if (is_e[i]) order.push_back(i);
  const int ne = static_cast<int>(order.size());
  for (int i = 0; i < n; ++i)
    if (!is_e[i]) order.push_back(i);
  Eigen::MatrixXd Hp(n, n);
  Eigen::VectorXd bp(n);
  for (int r = 0; r < n; ++r) {
    bp(r) = b(order[r]);
    for (int c = 0; c < n; ++c) Hp(r, c) = H(order[r], order[c]);
  }
  const SchurResult schur = SchurComplementDense(Hp, bp, ne);
  if (schur.eliminated_rank < ne) {
    throw std::runtime_error("SchurComplement: the eliminated block is not positive definite");
  }
  *H_reduced = schur.H;
  *b_reduced = schur.b;
}

ReducedSystem SchurComplement(const BlockSparseSystem& system, const std::vector<Key>& eliminate) {
  std::set<int> elim_vars;
  for (Key key : eliminate) {
    const int v = system.IndexOf(key);
    if (v < 0)
      throw std::invalid_argument("SchurComplement: " + key.ToString() +
                                  " is not a free variable of the system");
    elim_vars.insert(v);
  }
  std::vector<int> scalar;
  ReducedSystem out;
  int offset = 0;
  for (int v = 0; v < system.num_variables(); ++v) {
    if (elim_vars.count(v)) {
      for (int s = 0; s < system.var_dim(v); ++s) scalar.push_back(system.offset(v) + s);
    } else {
      out.keys.push_back(system.keys()[v]);
      out.offsets.push_back(offset);
      out.dims.push_back(system.var_dim(v));
      offset += system.var_dim(v);
    }
  }
  try {
    SchurComplement(system.DenseHessian(), system.rhs(), scalar, &out.H, &out.b);
  } catch (const std::runtime_error& e) {
    std::string names;
    for (Key k : eliminate) names += " " + k.ToString();
    throw std::runtime_error(std::string(e.what()) + " (eliminating" + names + ")");
  }
  return out;
}

}  // namespace dvio
