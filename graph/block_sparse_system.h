// Linearization of a FactorGraph into the Gauss-Newton normal equations H dx = b,
// H = sum_f J_f^T J_f, b = -sum_f J_f^T e_f (whitened and IRLS-reweighted, factor.h),
// stored block-sparse with a sparsity pattern computed ONCE (at construction) and reused
// by every later Linearize (no allocation per iteration).
//
// Storage: H is held as the values of a compressed-sparse-column (CSC) matrix whose column
// blocks are complete: column block j holds, for every variable i <= j sharing a factor with
// j, the full dim_i x dim_j block H_ij (the diagonal block H_jj in full, both triangles).
// Every column of block j therefore has the same length, and each block H_ij is a dense
// column-major sub-matrix with a fixed outer stride inside the value array. The upper
// triangle (row <= column) of this CSC is exactly what CHOLMOD (stype = 1) and the dense
// solver read, so H is assembled in place, without a copy.
//
// Variables in `constant_keys` (gauge fixing, marginalized priors kept fixed, ...) are not
// in the system: factors still see them, their Jacobians are never computed.
#pragma once

#include <Eigen/Core>
#include <set>
#include <unordered_map>
#include <vector>

#include "dvio/graph/factor_graph.h"
#include "dvio/graph/values.h"

namespace dvio {

// The CSC pattern of H (n x n), column blocks complete as described above.
struct SparsityPattern {
  int n = 0;                        // scalar dimension
  std::vector<int> col_ptr;         // n + 1
  std::vector<int> row_idx;         // nnz, sorted within each column
  std::vector<int> block_offsets;   // first scalar index of each variable, plus n at the end
  // Upper-triangular block adjacency: for each column block j, the row blocks i <= j.
  std::vector<std::vector<int>> block_rows;
  int nnz() const { return static_cast<int>(row_idx.size()); }
  int num_blocks() const { return static_cast<int>(block_offsets.size()) - 1; }
};

class BlockSparseSystem {
 public:
  // Orders the free variables (keys of `graph` in key order, minus `constant_keys`) and
  // computes the pattern. Throws std::invalid_argument if values miss a key of the graph.
  BlockSparseSystem(const FactorGraph& graph, const Values& values,
                    const std::set<Key>& constant_keys = {});

  // Fills H and b at `values` (same keys and types as at construction). Returns the total
  // cost sum_f 0.5 rho_f(|e_f|^2).
  double Linearize(const Values& values);

  // Total cost without linearizing (no allocation).
  double Cost(const Values& values) const;

  const SparsityPattern& pattern() const { return pattern_; }
  // CSC values of H (pattern().nnz()), valid after Linearize.
  const std::vector<double>& hessian_values() const { return h_values_; }
  // b = -J^T e (the Gauss-Newton right-hand side); the cost gradient is -b.
  const Eigen::VectorXd& rhs() const { return b_; }
  int dim() const { return pattern_.n; }
  int num_variables() const { return static_cast<int>(keys_.size()); }
  const std::vector<Key>& keys() const { return keys_; }
  // Index of a free key in the ordering, -1 if constant or absent.
  int IndexOf(Key key) const;
  int offset(int var) const { return pattern_.block_offsets[var]; }
  int var_dim(int var) const {
    return pattern_.block_offsets[var + 1] - pattern_.block_offsets[var];
  }
  // Position of the diagonal entry H(k, k) in hessian_values().
  const std::vector<int>& diagonal_positions() const { return diag_pos_; }
  // Position of H_ij's first entry (i <= j, -1 if the block is structurally zero) and the
  // column stride of column block j.
  int BlockStart(int i, int j) const;
  int column_stride(int j) const { return col_len_[j]; }

  // y = A x for the symmetric matrix A with this pattern whose upper triangle (row <= column)
  // is `values` (H itself, or H + lambda D built from hessian_values()), block by block
  // (x, y of size dim(); may not alias).
  void MultiplySymmetric(const double* values, const double* x, double* y) const;

  // Dense copy of H (symmetric, both triangles) for the dense solver, tests and the Schur
  // complement.
  Eigen::MatrixXd DenseHessian() const;

  // out[key] <- Retract(in[key], delta[offset(key)...]) for every free key; other keys of
  // `out` are left as they are. `out` must already hold every free key.
  void Retract(const Values& in, const Eigen::VectorXd& delta, Values* out) const;

 private:
  struct FactorSlot {
    std::vector<int> vars;             // per factor key: variable index or -1 (constant)
    std::vector<int> block_start;      // per (a, b) pair with vars[a] <= vars[b], a-major
    int residual_dim = 0;
  };
  const FactorGraph* graph_;
  std::vector<Key> keys_;
  std::unordered_map<Key, int> index_;
  SparsityPattern pattern_;
  std::vector<int> col_len_;           // per column block
  std::vector<std::vector<std::pair<int, int>>> block_start_;  // per column block j: (i, start)
  std::vector<int> diag_pos_;
  std::vector<FactorSlot> slots_;
  std::vector<double> h_values_;
  Eigen::VectorXd b_;
  // Scratch, sized once.
  mutable std::vector<double> residual_;
  std::vector<std::vector<double>> jacobians_;
  std::vector<double*> jacobian_ptrs_;
};

}  // namespace dvio
