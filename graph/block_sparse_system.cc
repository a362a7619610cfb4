// Block-sparse Gauss-Newton normal equations (see block_sparse_system.h; Triggs et al. 2000,
// "Bundle Adjustment - A Modern Synthesis", sec. 6, for the block structure of H).
#include "dvio/graph/block_sparse_system.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace dvio {
namespace {

using Stride = Eigen::OuterStride<>;

// H_ab += J_a^T J_b (target column-major with outer stride), fixed sizes.
template <int M, int NA, int NB>
void AccumulateFixed(const double* ja, const double* jb, double* h, int stride) {
  Eigen::Map<const Eigen::Matrix<double, M, NA>> a(ja);
  Eigen::Map<const Eigen::Matrix<double, M, NB>> b(jb);
  Eigen::Map<Eigen::Matrix<double, NA, NB>, 0, Stride> out(h, NA, NB, Stride(stride));
  out.noalias() += a.transpose() * b;
}

void AccumulateDynamic(const double* ja, const double* jb, int m, int na, int nb, double* h,
                       int stride) {
  Eigen::Map<const Eigen::MatrixXd> a(ja, m, na);
  Eigen::Map<const Eigen::MatrixXd> b(jb, m, nb);
  Eigen::Map<Eigen::MatrixXd, 0, Stride> out(h, na, nb, Stride(stride));
  out.noalias() += a.transpose() * b;
}

void Accumulate(const double* ja, const double* jb, int m, int na, int nb, double* h,
                int stride) {
  if (na == 6 && nb == 6) {
    if (m == 6) return AccumulateFixed<6, 6, 6>(ja, jb, h, stride);
    if (m == 12) return AccumulateFixed<12, 6, 6>(ja, jb, h, stride);
    if (m == 3) return AccumulateFixed<3, 6, 6>(ja, jb, h, stride);
  } else if (na == 3 && nb == 3) {
    if (m == 3) return AccumulateFixed<3, 3, 3>(ja, jb, h, stride);
    if (m == 6) return AccumulateFixed<6, 3, 3>(ja, jb, h, stride);
  }
  AccumulateDynamic(ja, jb, m, na, nb, h, stride);
}

}  // namespace

BlockSparseSystem::BlockSparseSystem(const FactorGraph& graph, const Values& values,
                                     const std::set<Key>& constant_keys)
    : graph_(&graph) {
  graph.CheckValuesCover(values);
  for (Key key : graph.Keys()) {
    if (constant_keys.count(key)) continue;
    index_.emplace(key, static_cast<int>(keys_.size()));
    keys_.push_back(key);
  }
  const int nv = static_cast<int>(keys_.size());
  pattern_.block_offsets.resize(nv + 1);
  pattern_.block_offsets[0] = 0;
  for (int v = 0; v < nv; ++v) {
    pattern_.block_offsets[v + 1] = pattern_.block_offsets[v] + values.Dim(keys_[v]);
  }
  pattern_.n = pattern_.block_offsets[nv];

  // Block adjacency (upper triangle, i <= j), always including the diagonal.
  std::vector<std::vector<int>> rows(nv);
  for (int v = 0; v < nv; ++v) rows[v].push_back(v);
  slots_.resize(graph.size());
  size_t max_jac = 0;
  size_t max_res = 0;
  size_t max_keys = 0;
  for (size_t f = 0; f < graph.size(); ++f) {
    const Factor& factor = *graph[f];
    FactorSlot& slot = slots_[f];
    slot.residual_dim = factor.residual_dim();
    max_res = std::max(max_res, static_cast<size_t>(slot.residual_dim));
    max_keys = std::max(max_keys, factor.size());
    for (size_t k = 0; k < factor.size(); ++k) {
      slot.vars.push_back(IndexOf(factor.keys()[k]));
      if (factor.variable_dim(k) != values.Dim(factor.keys()[k])) {
        throw std::invalid_argument(factor.Name() + ": variable " +
                                    factor.keys()[k].ToString() + " has dimension " +
                                    std::to_string(values.Dim(factor.keys()[k])) +
                                    ", the factor expects " +
                                    std::to_string(factor.variable_dim(k)));
      }
      max_jac = std::max(max_jac, static_cast<size_t>(slot.residual_dim * factor.variable_dim(k)));
    }
    for (int a : slot.vars) {
      for (int b : slot.vars) {
        if (a >= 0 && b >= 0 && a < b) rows[b].push_back(a);
      }
    }
  }
  for (auto& r : rows) {
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
  }

  // CSC with complete column blocks.
  col_len_.assign(nv, 0);
  block_start_.assign(nv, {});
  pattern_.col_ptr.assign(pattern_.n + 1, 0);
  size_t total = 0;
  for (int j = 0; j < nv; ++j) {
    size_t len = 0;
    for (int i : rows[j]) len += var_dim(i);
    total += len * var_dim(j);
  }
  pattern_.row_idx.reserve(total);
  int pos = 0;
  for (int j = 0; j < nv; ++j) {
    int len = 0;
    for (int i : rows[j]) len += var_dim(i);
    col_len_[j] = len;
    int row_off = 0;
    for (int i : rows[j]) {
      block_start_[j].emplace_back(i, pos + row_off);
      row_off += var_dim(i);
    }
    for (int c = 0; c < var_dim(j); ++c) {
      pattern_.col_ptr[offset(j) + c] = pos;
      for (int i : rows[j]) {
        for (int r = 0; r < var_dim(i); ++r) pattern_.row_idx.push_back(offset(i) + r);
      }
      pos += len;
    }
  }
  pattern_.col_ptr[pattern_.n] = pos;
  pattern_.block_rows = std::move(rows);

  diag_pos_.resize(pattern_.n);
  for (int j = 0; j < nv; ++j) {
    const int start = BlockStart(j, j);
    for (int c = 0; c < var_dim(j); ++c) diag_pos_[offset(j) + c] = start + c * col_len_[j] + c;
  }

  for (size_t f = 0; f < graph.size(); ++f) {
    FactorSlot& slot = slots_[f];
    for (int a : slot.vars) {
      for (int b : slot.vars) {
        if (a >= 0 && b >= 0 && a <= b) slot.block_start.push_back(BlockStart(a, b));
      }
    }
  }

  h_values_.assign(pattern_.row_idx.size(), 0.0);
  b_ = Eigen::VectorXd::Zero(pattern_.n);
  residual_.assign(max_res, 0.0);
  jacobians_.assign(max_keys, std::vector<double>(max_jac));
  jacobian_ptrs_.assign(max_keys, nullptr);
}

int BlockSparseSystem::IndexOf(Key key) const {
  auto it = index_.find(key);
  return it == index_.end() ? -1 : it->second;
}

int BlockSparseSystem::BlockStart(int i, int j) const {
  const auto& col = block_start_[j];
  auto it = std::lower_bound(col.begin(), col.end(), std::make_pair(i, -1));
  return (it != col.end() && it->first == i) ? it->second : -1;
}

double BlockSparseSystem::Linearize(const Values& values) {
  std::fill(h_values_.begin(), h_values_.end(), 0.0);
  b_.setZero();
  double cost = 0.0;
  for (size_t f = 0; f < slots_.size(); ++f) {
    const Factor& factor = *(*graph_)[f];
    const FactorSlot& slot = slots_[f];
    const size_t nk = slot.vars.size();
    for (size_t k = 0; k < nk; ++k) {
      jacobian_ptrs_[k] = slot.vars[k] >= 0 ? jacobians_[k].data() : nullptr;
    }
    cost += factor.Linearize(values, residual_.data(), jacobian_ptrs_.data());
    const int m = slot.residual_dim;
    Eigen::Map<const Eigen::VectorXd> e(residual_.data(), m);
    size_t pair = 0;
    for (size_t ka = 0; ka < nk; ++ka) {
      const int a = slot.vars[ka];
      if (a < 0) continue;
      const int na = var_dim(a);
      if (m == 12 && na == 6) {
        b_.segment<6>(offset(a)).noalias() -=
            Eigen::Map<const Eigen::Matrix<double, 12, 6>>(jacobians_[ka].data()).transpose() *
            Eigen::Map<const Eigen::Matrix<double, 12, 1>>(residual_.data());
      } else if (m == 6 && na == 6) {
        b_.segment<6>(offset(a)).noalias() -=
            Eigen::Map<const Eigen::Matrix<double, 6, 6>>(jacobians_[ka].data()).transpose() *
            Eigen::Map<const Eigen::Matrix<double, 6, 1>>(residual_.data());
      } else {
        Eigen::Map<const Eigen::MatrixXd> ja(jacobians_[ka].data(), m, na);
        b_.segment(offset(a), na).noalias() -= ja.transpose() * e;
      }
      for (size_t kb = 0; kb < nk; ++kb) {
        const int b = slot.vars[kb];
        if (b < 0 || a > b) continue;
        Accumulate(jacobians_[ka].data(), jacobians_[kb].data(), m, na, var_dim(b),
                   h_values_.data() + slot.block_start[pair], col_len_[b]);
        ++pair;
      }
    }
  }
  return cost;
}

double BlockSparseSystem::Cost(const Values& values) const {
  // Same as FactorGraph::Error, without a temporary per factor.
  double cost = 0.0;
  for (const auto& factor : *graph_) cost += factor->Linearize(values, residual_.data(), nullptr);
  return cost;
}

namespace {

template <int D>
void MultiplyBlocksFixed(const std::vector<std::vector<std::pair<int, int>>>& block_start,
                         const std::vector<int>& col_len, const double* values, const double* x,
                         double* y) {
  using Vec = Eigen::Matrix<double, D, 1>;
  using Block = Eigen::Map<const Eigen::Matrix<double, D, D>, 0, Stride>;
  for (size_t j = 0; j < block_start.size(); ++j) {
    const int stride = col_len[j];
    const Eigen::Map<const Vec> xj(x + D * j);
    Vec yj = Vec::Zero();
    for (const auto& [i, start] : block_start[j]) {
      const Block b(values + start, D, D, Stride(stride));
      if (static_cast<size_t>(i) == j) {
        yj.noalias() += b.template selfadjointView<Eigen::Upper>() * xj;
      } else {
        Eigen::Map<Vec>(y + D * i).noalias() += b * xj;
        yj.noalias() += b.transpose() * Eigen::Map<const Vec>(x + D * i);
      }
    }
    Eigen::Map<Vec>(y + D * j) += yj;
  }
}

}  // namespace

void BlockSparseSystem::MultiplySymmetric(const double* values, const double* x,
                                          double* y) const {
  const int n = pattern_.n;
  std::fill(y, y + n, 0.0);
  const int nv = num_variables();
  bool all6 = true, all3 = true;
  for (int v = 0; v < nv; ++v) {
    all6 = all6 && var_dim(v) == 6;
    all3 = all3 && var_dim(v) == 3;
  }
  if (nv > 0 && all6) return MultiplyBlocksFixed<6>(block_start_, col_len_, values, x, y);
  if (nv > 0 && all3) return MultiplyBlocksFixed<3>(block_start_, col_len_, values, x, y);
  for (int j = 0; j < nv; ++j) {
    const int dj = var_dim(j), oj = offset(j);
    const Eigen::Map<const Eigen::VectorXd> xj(x + oj, dj);
    Eigen::Map<Eigen::VectorXd> yj(y + oj, dj);
    for (const auto& [i, start] : block_start_[j]) {
      const int di = var_dim(i), oi = offset(i);
      const Eigen::Map<const Eigen::MatrixXd, 0, Stride> b(values + start, di, dj,
                                                            Stride(col_len_[j]));
      if (i == j) {
        yj.noalias() += b.selfadjointView<Eigen::Upper>() * xj;
      } else {
        Eigen::Map<Eigen::VectorXd>(y + oi, di).noalias() += b * xj;
        yj.noalias() += b.transpose() * Eigen::Map<const Eigen::VectorXd>(x + oi, di);
      }
    }
  }
}

Eigen::MatrixXd BlockSparseSystem::DenseHessian() const {
  const int n = pattern_.n;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  for (int c = 0; c < n; ++c) {
    for (int p = pattern_.col_ptr[c]; p < pattern_.col_ptr[c + 1]; ++p) {
      const int r = pattern_.row_idx[p];
      if (r <= c) {
        h(r, c) = h_values_[p];
        h(c, r) = h_values_[p];
      }
    }
  }
  return h;
}

void BlockSparseSystem::Retract(const Values& in, const Eigen::VectorXd& delta,
                                Values* out) const {
  for (size_t v = 0; v < keys_.size(); ++v) {
    out->Update(keys_[v], dvio::Retract(in.variable(keys_[v]), delta.data() + offset(v)));
  }
}

}  // namespace dvio
