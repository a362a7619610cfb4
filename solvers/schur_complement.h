// Schur complement of a variable subset in the Gauss-Newton normal equations H dx = b
// (graph/block_sparse_system.h): ordering the unknowns [kept k, eliminated e],
//     H_r = H_kk - H_ke H_ee^-1 H_ek,      b_r = b_k - H_ke H_ee^-1 b_e,
// so that H_r dx_k = b_r gives exactly the kept part of the full solution (Triggs et al.
// 2000, sec. 6.1; the basis of marginalization and of BA landmark elimination).
// Dense over the kept variables (meant for sliding windows and tests). One dense kernel,
// SchurComplementDense, serves both uses: the solver's SchurComplement requires H_ee to be
// positive definite (std::runtime_error otherwise); the marginalizer accepts a rank-deficient
// H_ee (free directions of the removed states are dropped by the pseudo-inverse).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "dvio/graph/block_sparse_system.h"

namespace dvio {

struct ReducedSystem {
  std::vector<Key> keys;     // kept variables, in the system's order
  std::vector<int> offsets;  // offset of each kept variable in H/b
  std::vector<int> dims;
  Eigen::MatrixXd H;
  Eigen::VectorXd b;  // same sign convention as BlockSparseSystem::rhs() (b = -J^T e)
};

// After system.Linearize(values). Keys not in the system (constant) are an error.
ReducedSystem SchurComplement(const BlockSparseSystem& system, const std::vector<Key>& eliminate);

struct SchurResult {
  Eigen::MatrixXd H;        // reduced Hessian over the kept block
  Eigen::VectorXd b;        // reduced gradient
  int eliminated_rank = 0;  // rank of H_MM used (== m unless some directions were free)
};

// Eliminates the first m unknowns of (H, b) by the Schur complement, with the
// eigen-decomposition pseudo-inverse of H_MM (eigenvalues <= rank_tolerance * max dropped);
// a clearly positive definite H_MM (Cholesky reciprocal condition > 1e3 rank_tolerance)
// takes the Cholesky inverse instead (the same result, faster).
SchurResult SchurComplementDense(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, int m,
                                 double rank_tolerance = 1e-12);

// The same on a dense symmetric H, eliminating the scalar indices `eliminate`; throws
// std::runtime_error if H_ee is not positive definite.
void SchurComplement(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                     const std::vector<int>& eliminate, Eigen::MatrixXd* H_reduced,
                     Eigen::VectorXd* b_reduced);

}  // namespace dvio
