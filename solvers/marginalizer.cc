// Schur-complement marginalization into a first-estimate prior (PAPER.md eq. 19); see the
// header. Dense throughout: the sliding windows it serves are small.
#include "dvio/solvers/marginalizer.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <set>
#include <stdexcept>

namespace dvio {

int DenseLinearSystem::OffsetOf(Key key) const {
  const auto it = std::find(keys.begin(), keys.end(), key);
  return it == keys.end() ? -1 : offsets[it - keys.begin()];
}

DenseLinearSystem LinearizeDense(const std::vector<std::shared_ptr<const Factor>>& factors,
                                 const Values& values, const std::vector<Key>& ordering,
                                 bool hold_others_constant) {
  DenseLinearSystem sys;
  DenseLinearizeScratch scratch;
  scratch.residual.reserve(64);
  scratch.jacobians.reserve(64 * 16);
  LinearizeDense(factors, values, ordering, &sys, &scratch, hold_others_constant);
  return sys;
}

void LinearizeDense(const std::vector<std::shared_ptr<const Factor>>& factors,
                    const Values& values, const std::vector<Key>& ordering,
                    DenseLinearSystem* sys_out, DenseLinearizeScratch* scratch,
                    bool hold_others_constant) {
  DenseLinearSystem& sys = *sys_out;
  sys.keys = ordering;
  sys.offsets.clear();
  sys.dims.clear();
  sys.cost = 0.0;
  int n = 0;
  for (Key key : ordering) {
    sys.offsets.push_back(n);
    sys.dims.push_back(values.Dim(key));
    n += sys.dims.back();
  }
  sys.H.setZero(n, n);
  sys.b.setZero(n);
  // Scratch for every factor's residual and Jacobian blocks, grown to the largest factor and
  // reused (no allocation per block per factor, none at all once the caller keeps it).
  std::vector<double>& r_storage = scratch->residual;
  std::vector<double>& J_storage = scratch->jacobians;
  std::vector<double*>& ptr = scratch->jacobian_ptrs;
  std::vector<int>& col = scratch->columns;
  std::vector<int>& jdim = scratch->dims;
  for (const auto& factor : factors) {
    const int m = factor->residual_dim();
    const size_t k = factor->size();
    // A marginal prior with its fixed (first-estimate) Jacobian S: H = S^T S is constant
    // (cached in the factor), only the residual moves. Same numbers, no per-call product.
    const auto* prior = dynamic_cast<const MarginalPriorFactor*>(factor.get());
    if (prior != nullptr && prior->has_fixed_linearization_point()) {
      col.resize(k);
      bool all_in = true;
      for (size_t i = 0; i < k; ++i) {
        col[i] = sys.OffsetOf(factor->keys()[i]);
        all_in = all_in && col[i] >= 0;
      }
      if (all_in) {
        r_storage.resize(std::max<size_t>(r_storage.size(), m));
        Eigen::Map<Eigen::VectorXd> r(r_storage.data(), m);
        sys.cost += factor->Linearize(values, r.data(), nullptr);
        if (!r.allFinite()) {
          throw std::runtime_error("LinearizeDense: MarginalPriorFactor on " +
                                   factor->keys()[0].ToString() + " has a non-finite residual");
        }
        const Eigen::MatrixXd& S = prior->sqrt_information();
        const Eigen::MatrixXd& Hp = prior->CachedHessian();
        Eigen::VectorXd& g = scratch->prior_gradient;
        g.noalias() = S.transpose() * r;
        int oi = 0;
        for (size_t i = 0; i < k; ++i) {
          const int di = prior->variable_dim(i);
          sys.b.segment(col[i], di) += g.segment(oi, di);
          int oj = 0;
          for (size_t j = 0; j < k; ++j) {
            const int dj = prior->variable_dim(j);
            if (col[i] <= col[j]) sys.H.block(col[i], col[j], di, dj) += Hp.block(oi, oj, di, dj);
            oj += dj;
          }
          oi += di;
        }
        continue;
      }
    }
    ptr.resize(k);
    col.resize(k);
    jdim.resize(k);
    size_t jac_size = 0;
    for (size_t i = 0; i < k; ++i) {
      col[i] = sys.OffsetOf(factor->keys()[i]);
      jdim[i] = factor->variable_dim(i);
      if (col[i] < 0 && !hold_others_constant) {
        throw std::invalid_argument("LinearizeDense: " + factor->Name() + " touches " +
                                    factor->keys()[i].ToString() + ", not in the ordering");
      }
      if (col[i] >= 0) jac_size += static_cast<size_t>(m) * jdim[i];
    }
    r_storage.resize(std::max<size_t>(r_storage.size(), m));
    J_storage.resize(std::max(J_storage.size(), jac_size));
    size_t offset = 0;
    for (size_t i = 0; i < k; ++i) {
      if (col[i] < 0) {
        ptr[i] = nullptr;
        continue;
      }
      ptr[i] = J_storage.data() + offset;
      offset += static_cast<size_t>(m) * jdim[i];
    }
    Eigen::Map<Eigen::VectorXd> r(r_storage.data(), m);
    sys.cost += factor->Linearize(values, r.data(), ptr.data());
    if (!r.allFinite()) {
      throw std::runtime_error("LinearizeDense: " + factor->Name() + " on " +
                               factor->keys()[0].ToString() + " has a non-finite residual");
    }
    for (size_t i = 0; i < k; ++i) {
      if (col[i] < 0) continue;
      const Eigen::Map<const Eigen::MatrixXd> Ji(ptr[i], m, jdim[i]);
      if (!Ji.allFinite()) {
        throw std::runtime_error("LinearizeDense: " + factor->Name() + " has a non-finite " +
                                 "Jacobian for " + factor->keys()[i].ToString());
      }
      const int di = jdim[i];
      sys.b.segment(col[i], di).noalias() += Ji.transpose() * r;
      // Upper blocks only (mirrored below); coefficient-wise products: these blocks are
      // small (<= 15 x 9), where Eigen's blocked GEMM is mostly packing overhead.
      for (size_t j = i; j < k; ++j) {
        if (col[j] < 0) continue;
        const Eigen::Map<const Eigen::MatrixXd> Jj(ptr[j], m, jdim[j]);
        if (col[i] <= col[j]) {
          sys.H.block(col[i], col[j], di, jdim[j]).noalias() += Ji.transpose().lazyProduct(Jj);
        } else {
          sys.H.block(col[j], col[i], jdim[j], di).noalias() += Jj.transpose().lazyProduct(Ji);
        }
      }
    }
  }
  sys.H.triangularView<Eigen::StrictlyLower>() = sys.H.transpose();
}

MarginalizationResult Marginalize(const FactorGraph& graph, const Values& values,
                                  const std::vector<Key>& keys_to_remove,
                                  const MarginalizerOptions& options,
                                  const Values* prior_linearization_point,
                                  MarginalizeWorkspace* workspace) {
  MarginalizeWorkspace local;
  MarginalizeWorkspace& ws = workspace != nullptr ? *workspace : local;
  // Sorted, unique key lists (a std::set's order, without its nodes).
  const auto sort_unique = [](std::vector<Key>* keys) {
    std::sort(keys->begin(), keys->end());
    keys->erase(std::unique(keys->begin(), keys->end()), keys->end());
  };
  std::vector<Key>& removed = ws.removed;
  removed.assign(keys_to_remove.begin(), keys_to_remove.end());
  sort_unique(&removed);
  const auto is_removed = [&removed](Key k) {
    return std::binary_search(removed.begin(), removed.end(), k);
  };
  for (Key key : removed) {
    if (!values.contains(key)) {
      throw std::invalid_argument("Marginalize: " + key.ToString() + " is not in the values");
    }
  }
  MarginalizationResult out;
  std::vector<std::shared_ptr<const Factor>>& touching = ws.touching;
  std::vector<Key>& neighbours = ws.neighbours;
  touching.clear();
  neighbours.clear();
  for (size_t i = 0; i < graph.size(); ++i) {
    const auto& factor = graph[i];
    const bool touches =
        std::any_of(factor->keys().begin(), factor->keys().end(), is_removed);
    if (!touches) {
      out.remaining.Add(factor);
      continue;
    }
    out.marginalized_factors.push_back(i);
    touching.push_back(factor);
    for (Key k : factor->keys()) {
      if (!is_removed(k)) neighbours.push_back(k);
    }
  }
  sort_unique(&neighbours);
  std::vector<Key>& ordering = ws.ordering;
  ordering.assign(removed.begin(), removed.end());
  out.neighbour_keys.assign(neighbours.begin(), neighbours.end());
  ordering.insert(ordering.end(), out.neighbour_keys.begin(), out.neighbour_keys.end());
  LinearizeDense(touching, values, ordering, &ws.sys, &ws.linearize_scratch);
  touching.clear();  // the workspace does not keep the marginalized factors alive
  const DenseLinearSystem& sys = ws.sys;
  int m = 0;
  for (Key key : removed) m += values.Dim(key);
  out.eliminated_dim = m;
  const SchurResult schur = SchurComplementDense(sys.H, sys.b, m, options.rank_tolerance);
  out.eliminated_rank = schur.eliminated_rank;
  if (!out.neighbour_keys.empty()) {
    const double scale = sys.H.size() > 0 ? sys.H.cwiseAbs().maxCoeff() : 0.0;
    Values x0;
    Eigen::VectorXd b0 = schur.b;
    if (prior_linearization_point != nullptr) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(schur.b.size());
      int offset = 0;
      for (Key key : out.neighbour_keys) {
        const int dim = values.Dim(key);
        if (prior_linearization_point->contains(key)) {
          const Variable& lin = prior_linearization_point->variable(key);
          x0.Insert(key, lin);
          Local(lin, values.variable(key), d.data() + offset);
        } else {
          x0.Insert(key, values.variable(key));
        }
        offset += dim;
      }
      b0 -= schur.H * d;
    }
    out.prior = MarginalPriorFactor::FromHessian(
        out.neighbour_keys, prior_linearization_point ? x0 : values, schur.H, b0,
        options.rank_tolerance, 1e-8, options.absolute_tolerance * scale);
    if (out.prior) out.remaining.Add(out.prior);
  }
  return out;
}

}  // namespace dvio
