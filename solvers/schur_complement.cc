// Schur complement (schur_complement.h).
#include "solvers/schur_complement.h"

#include <Eigen/Cholesky>
#include <set>
#include <stdexcept>

namespace dvio {

void SchurComplement(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                     const std::vector<int>& eliminate, Eigen::MatrixXd* H_reduced,
                     Eigen::VectorXd* b_reduced) {
  const int n = static_cast<int>(H.rows());
  std::vector<bool> is_e(n, false);
  for (int i : eliminate) {
    if (i < 0 || i >= n) throw std::invalid_argument("SchurComplement: index out of range");
    is_e[i] = true;
  }
  std::vector<int> k_idx, e_idx;
  for (int i = 0; i < n; ++i) (is_e[i] ? e_idx : k_idx).push_back(i);
  const int nk = static_cast<int>(k_idx.size()), ne = static_cast<int>(e_idx.size());
  Eigen::MatrixXd Hkk(nk, nk), Hke(nk, ne), Hee(ne, ne);
  Eigen::VectorXd bk(nk), be(ne);
  for (int r = 0; r < nk; ++r) {
    bk(r) = b(k_idx[r]);
    for (int c = 0; c < nk; ++c) Hkk(r, c) = H(k_idx[r], k_idx[c]);
    for (int c = 0; c < ne; ++c) Hke(r, c) = H(k_idx[r], e_idx[c]);
  }
  for (int r = 0; r < ne; ++r) {
    be(r) = b(e_idx[r]);
    for (int c = 0; c < ne; ++c) Hee(r, c) = H(e_idx[r], e_idx[c]);
  }
  Eigen::LLT<Eigen::MatrixXd> llt(Hee);
  if (llt.info() != Eigen::Success) {
    throw std::runtime_error("SchurComplement: the eliminated block is not positive definite");
  }
  const Eigen::MatrixXd X = llt.solve(Hke.transpose());  // H_ee^-1 H_ek
  *H_reduced = Hkk - Hke * X;
  *H_reduced = 0.5 * (*H_reduced + H_reduced->transpose()).eval();
  *b_reduced = bk - X.transpose() * be;
}

ReducedSystem SchurComplement(const BlockSparseSystem& system, const std::vector<Key>& eliminate) {
  std::set<int> elim_vars;
  for (Key key : eliminate) {
    const int v = system.IndexOf(key);
    if (v < 0) throw std::invalid_argument("SchurComplement: " + key.ToString() + " is not a free variable of the system");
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
