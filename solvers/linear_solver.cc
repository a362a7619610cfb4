// Dense LDLT and CHOLMOD supernodal solvers (linear_solver.h).
#include "dvio/solvers/linear_solver.h"

#include <cholmod.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace dvio {

const char* ToString(LinearSolverStatus status) {
  switch (status) {
    case LinearSolverStatus::kOk: return "ok";
    case LinearSolverStatus::kNotPositiveDefinite: return "not positive definite";
    case LinearSolverStatus::kFailed: return "failed";
  }
  return "?";
}

std::string LinearSolverNameProblem(const std::string& name) {
  try {
    MakeLinearSolver(name);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::unique_ptr<LinearSolver> MakeLinearSolver(const std::string& name) {
  if (name == "dense") return std::make_unique<DenseLdltSolver>();
  if (name.rfind("cholmod", 0) == 0) {
    CholmodOptions o;
    std::string rest = name.substr(7);
    auto eat = [&rest](const std::string& token) {
      const auto pos = rest.find(token);
      if (pos == std::string::npos) return false;
      rest.erase(pos, token.size());
      return true;
    };
    if (eat("_simplicial")) o.factorization = "simplicial";
    if (eat("_supernodal")) o.factorization = "supernodal";
    if (eat("_amd")) o.ordering = "amd";
    else if (eat("_metis")) o.ordering = "metis";
    else if (eat("_nesdis")) o.ordering = "nesdis";
    if (rest.empty()) return std::make_unique<CholmodSolver>(o);
  }
  throw std::invalid_argument("unknown linear solver '" + name + "' (expected dense or cholmod)");
}

// ---------------------------------------------------------------- dense
struct DenseLdltSolver::Impl {
  SparsityPattern pattern;
  Eigen::MatrixXd h;
  Eigen::LDLT<Eigen::MatrixXd, Eigen::Upper> ldlt;
};

DenseLdltSolver::DenseLdltSolver() : impl_(std::make_unique<Impl>()) {}
DenseLdltSolver::~DenseLdltSolver() = default;

LinearSolverStatus DenseLdltSolver::Analyze(const SparsityPattern& pattern) {
  impl_->pattern = pattern;
  impl_->h.setZero(pattern.n, pattern.n);
  // No preallocated LDLT here: Eigen's LDLT(Index) leaves m_info uninitialized and the move
  // assignment then reads it (UBSan: invalid ComputationInfo); Factorize's compute() sizes it.
  return LinearSolverStatus::kOk;
}

LinearSolverStatus DenseLdltSolver::Factorize(const double* values) {
  const SparsityPattern& p = impl_->pattern;
  Eigen::MatrixXd& h = impl_->h;
  for (int c = 0; c < p.n; ++c) {
    for (int k = p.col_ptr[c]; k < p.col_ptr[c + 1]; ++k) {
      if (p.row_idx[k] <= c) h(p.row_idx[k], c) = values[k];
    }
  }
  impl_->ldlt.compute(h);
  if (impl_->ldlt.info() != Eigen::Success) {
    message_ = "Eigen LDLT failed";
    return LinearSolverStatus::kFailed;
  }
  // Positive pivots (scale-free: NIST problems have parameters 1e-9 next to 1e3).
  const Eigen::VectorXd d = impl_->ldlt.vectorD();
  for (int i = 0; i < d.size(); ++i) {
    if (!(d(i) > 0.0) || !std::isfinite(d(i))) {
      message_ = "LDLT pivot " + std::to_string(i) + " is " + std::to_string(d(i));
      return LinearSolverStatus::kNotPositiveDefinite;
    }
  }
  return LinearSolverStatus::kOk;
}

LinearSolverStatus DenseLdltSolver::Solve(const double* b, double* x) {
  const int n = impl_->pattern.n;
  Eigen::Map<Eigen::VectorXd>(x, n) = impl_->ldlt.solve(Eigen::Map<const Eigen::VectorXd>(b, n));
  return LinearSolverStatus::kOk;
}

// ---------------------------------------------------------------- CHOLMOD
struct CholmodSolver::Impl {
  cholmod_common common;
  cholmod_sparse* a = nullptr;
  cholmod_factor* factor = nullptr;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  int n = 0;
  std::vector<int> perm;     // fill-reducing, postordered: row q of P H P^T is row perm[q] of H
  std::vector<int> source;   // per entry of the permuted matrix a: its position in H's values
  std::vector<double> b;     // permuted right-hand side
  CholmodOptions options;
  explicit Impl(CholmodOptions o) : options(std::move(o)) {
    cholmod_start(&common);
    common.print = 0;
  }
  void Free() {
    if (a) cholmod_free_sparse(&a, &common);
    if (factor) cholmod_free_factor(&factor, &common);
    if (x) cholmod_free_dense(&x, &common);
    if (y) cholmod_free_dense(&y, &common);
    if (e) cholmod_free_dense(&e, &common);
  }
  ~Impl() {
    Free();
    cholmod_finish(&common);
  }
};

CholmodSolver::CholmodSolver(CholmodOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}
CholmodSolver::~CholmodSolver() = default;

double CholmodSolver::factor_nnz() const { return impl_->common.lnz; }
double CholmodSolver::factor_flops() const { return impl_->common.fl; }
double CholmodSolver::SolvesPerFactorization() const {
  // Measured (benchmarks/pose_graph_bench --factor-timing, thread CPU time, ATLAS BLAS,
  // natural-order factorization of the pre-permuted matrix) on the SE-Sync 3D graphs: one
  // supernodal factorization costs 19-31 solves, one simplicial 26-55 (26-47 where "auto"
  // picks it), nearly independent of the density of L (denser factors run at a higher flop
  // rate, while a solve stays memory-bound), so the flop estimate fl / (4 nnz(L)) is off by
  // up to 3x either way.
  if (impl_->factor == nullptr) return 0.0;
  return impl_->factor->is_super ? 22.0 : 30.0;
}

LinearSolverStatus CholmodSolver::Analyze(const SparsityPattern& pattern) {
  Impl& m = *impl_;
  cholmod_common* c = &m.common;
  m.Free();
  m.n = pattern.n;
  const int nb = pattern.num_blocks();

  // Fill-reducing ordering of the block graph (upper triangle, pattern only).
  int block_nnz = 0;
  for (const auto& rows : pattern.block_rows) block_nnz += static_cast<int>(rows.size());
  cholmod_sparse* ab = cholmod_allocate_sparse(nb, nb, block_nnz, 1, 1, 1, CHOLMOD_PATTERN, c);
  if (ab == nullptr) {
    message_ = "cholmod_allocate_sparse failed";
    return LinearSolverStatus::kFailed;
  }
  int* bp = static_cast<int*>(ab->p);
  int* bi = static_cast<int*>(ab->i);
  int k = 0;
  for (int j = 0; j < nb; ++j) {
    bp[j] = k;
    for (int i : pattern.block_rows[j]) bi[k++] = i;
  }
  bp[nb] = k;
  const std::string& ord = m.options.ordering;
  auto set_method = [c](int slot, const std::string& name) {
    c->method[slot].ordering = name == "amd" ? CHOLMOD_AMD : name == "metis" ? CHOLMOD_METIS
                          : name == "nesdis" ? CHOLMOD_NESDIS : -1;
    return c->method[slot].ordering >= 0;
  };
  c->nmethods = 1;
  if (!set_method(0, ord == "best" ? "amd" : ord)) {
    message_ = "unknown CHOLMOD ordering '" + ord + "'";
    cholmod_free_sparse(&ab, c);
    return LinearSolverStatus::kFailed;
  }
  c->supernodal = CHOLMOD_SIMPLICIAL;
  c->method[0].nd_small = static_cast<size_t>(m.options.nd_small);
  c->method[1].nd_small = static_cast<size_t>(m.options.nd_small);
  c->method[2].nd_small = static_cast<size_t>(m.options.nd_small);
  c->postorder = 1;  // the block ordering is used as the final (postordered) ordering
  cholmod_factor* lb = cholmod_analyze(ab, c);
  // Density of the scalar factor, estimated from the block factor: flops grow with d^3 and
  // nnz with d^2 for blocks of size d.
  const double d = nb > 0 ? static_cast<double>(pattern.n) / nb : 1.0;
  const double ratio = (lb != nullptr && c->lnz > 0) ? c->fl / c->lnz * d : 0.0;
  if (lb != nullptr && ord == "best" && ratio > m.options.dense_ratio) {
    const double lnz_amd = c->lnz, fl_amd = c->fl;
    set_method(0, "nesdis");
    cholmod_factor* nd = cholmod_analyze(ab, c);
    if (nd != nullptr && c->lnz < lnz_amd) {
      cholmod_free_factor(&lb, c);
      lb = nd;
    } else {
      if (nd != nullptr) cholmod_free_factor(&nd, c);
      c->lnz = lnz_amd;
      c->fl = fl_amd;
    }
  }
  const std::string& fact = m.options.factorization;
  const bool supernodal = fact == "supernodal" || (fact == "auto" && ratio > m.options.dense_ratio);
  c->supernodal = supernodal ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
  c->final_ll = 1;
  for (int r = 0; r < 3; ++r) {
    c->nrelax[r] = m.options.nrelax[r];
    c->zrelax[r] = m.options.zrelax[r];
  }
  cholmod_free_sparse(&ab, c);
  if (lb == nullptr) {
    message_ = "cholmod_analyze (block ordering) failed, status " + std::to_string(c->status);
    return LinearSolverStatus::kFailed;
  }
  std::vector<int> perm;
  perm.reserve(pattern.n);
  const int* block_perm = static_cast<const int*>(lb->Perm);
  for (int q = 0; q < nb; ++q) {
    const int b = block_perm[q];
    for (int s = pattern.block_offsets[b]; s < pattern.block_offsets[b + 1]; ++s) perm.push_back(s);
  }
  cholmod_free_factor(&lb, c);

  // The block ordering lb->Perm is postordered (Common->postorder, CHOLMOD's default, was on
  // for the block analysis). With dense diagonal blocks the scalar elimination tree is the
  // block tree with every node expanded into a chain, so the scalar expansion `perm` is a
  // postorder of it as well and needs no second scalar analysis.
  m.perm = std::move(perm);
  // The permuted matrix P H P^T in the layout CHOLMOD factorizes without any transpose or
  // allocation (cholmod_factorize with the natural ordering): the lower triangle for the
  // supernodal factorization, the upper triangle for the simplicial one. m.source[k] is the
  // position in the caller's CSC value array of the k-th permuted entry.
  std::vector<int> inverse(m.n);
  for (int q = 0; q < m.n; ++q) inverse[m.perm[q]] = q;
  // Two passes (count, fill) over the upper triangle of H, then each column sorted by row.
  std::vector<int> count(m.n + 1, 0);
  auto target = [&](int row, int col) {  // (row, column) in the permuted matrix
    const int pi = inverse[row], pj = inverse[col];
    const int lo = std::min(pi, pj), hi = std::max(pi, pj);
    return supernodal ? std::make_pair(hi, lo) : std::make_pair(lo, hi);
  };
  for (int col = 0; col < m.n; ++col) {
    for (int k = pattern.col_ptr[col]; k < pattern.col_ptr[col + 1]; ++k) {
      if (pattern.row_idx[k] <= col) ++count[target(pattern.row_idx[k], col).second + 1];
    }
  }
  for (int q = 0; q < m.n; ++q) count[q + 1] += count[q];
  const size_t nnz = static_cast<size_t>(count[m.n]);
  std::vector<std::pair<int, int>> entries(nnz);  // (row, source), column by column
  std::vector<int> next(count.begin(), count.end() - 1);
  for (int col = 0; col < m.n; ++col) {
    for (int k = pattern.col_ptr[col]; k < pattern.col_ptr[col + 1]; ++k) {
      if (pattern.row_idx[k] > col) continue;  // the upper triangle holds H
      const auto [row, column] = target(pattern.row_idx[k], col);
      entries[next[column]++] = {row, k};
    }
  }
  m.a = cholmod_allocate_sparse(m.n, m.n, nnz, 1, 1, supernodal ? -1 : 1, CHOLMOD_REAL, c);
  if (m.a == nullptr) {
    message_ = "cholmod_allocate_sparse failed";
    return LinearSolverStatus::kFailed;
  }
  int* ap = static_cast<int*>(m.a->p);
  int* ai = static_cast<int*>(m.a->i);
  double* ax = static_cast<double*>(m.a->x);
  m.source.resize(nnz);
  for (int col = 0; col < m.n; ++col) {
    ap[col] = count[col];
    std::sort(entries.begin() + count[col], entries.begin() + count[col + 1]);
  }
  ap[m.n] = count[m.n];
  for (size_t pos = 0; pos < nnz; ++pos) {
    ai[pos] = entries[pos].first;
    ax[pos] = 0.0;
    m.source[pos] = entries[pos].second;
  }
  c->nmethods = 1;
  c->method[0].ordering = CHOLMOD_NATURAL;
  c->postorder = 0;
  m.factor = cholmod_analyze(m.a, c);
  if (m.factor == nullptr) {
    message_ = "cholmod_analyze (natural ordering) failed, status " + std::to_string(c->status);
    return LinearSolverStatus::kFailed;
  }
  if (m.factor->ordering != CHOLMOD_NATURAL) {
    message_ = "cholmod_analyze did not keep the natural ordering";
    return LinearSolverStatus::kFailed;
  }
  m.b.resize(m.n);
  return LinearSolverStatus::kOk;
}

LinearSolverStatus CholmodSolver::Factorize(const double* values) {
  Impl& m = *impl_;
  if (m.factor == nullptr) {
    message_ = "Factorize before a successful Analyze";
    return LinearSolverStatus::kFailed;
  }
  double* ax = static_cast<double*>(m.a->x);
  const int* source = m.source.data();
  const size_t nnz = m.source.size();
  for (size_t k = 0; k < nnz; ++k) ax[k] = values[source[k]];
  const int ok = cholmod_factorize(m.a, m.factor, &m.common);
  if (m.common.status == CHOLMOD_NOT_POSDEF || static_cast<int>(m.factor->minor) < m.n) {
    message_ = "CHOLMOD: matrix not positive definite at column " +
               std::to_string(m.factor->minor);
    return LinearSolverStatus::kNotPositiveDefinite;
  }
  if (!ok || m.common.status < CHOLMOD_OK) {
    message_ = "cholmod_factorize failed, status " + std::to_string(m.common.status);
    return LinearSolverStatus::kFailed;
  }
  return LinearSolverStatus::kOk;
}

LinearSolverStatus CholmodSolver::Solve(const double* b, double* x) {
  Impl& m = *impl_;
  cholmod_dense rhs;
  rhs.nrow = m.n;
  rhs.ncol = 1;
  rhs.nzmax = m.n;
  rhs.d = m.n;
  for (int q = 0; q < m.n; ++q) m.b[q] = b[m.perm[q]];
  rhs.x = m.b.data();
  rhs.z = nullptr;
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  if (!cholmod_solve2(CHOLMOD_A, m.factor, &rhs, nullptr, &m.x, nullptr, &m.y, &m.e, &m.common)) {
    message_ = "cholmod_solve2 failed, status " + std::to_string(m.common.status);
    return LinearSolverStatus::kFailed;
  }
  const double* y = static_cast<const double*>(m.x->x);
  for (int q = 0; q < m.n; ++q) x[m.perm[q]] = y[q];
  return LinearSolverStatus::kOk;
}

}  // namespace dvio
