// Schur complement of a variable subset in the Gauss-Newton normal equations H dx = b
// (graph/block_sparse_system.h): ordering the unknowns [kept k, eliminated e],
//     H_r = H_kk - H_ke H_ee^-1 H_ek,      b_r = b_k - H_ke H_ee^-1 b_e,
// so that H_r dx_k = b_r gives exactly the kept part of the full solution (Triggs et al.
// 2000, sec. 6.1; the basis of marginalization and of BA landmark elimination).
// Dense over the kept variables (meant for sliding windows and tests); H_ee must be
// positive definite (std::runtime_error naming the first offending key otherwise).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph/block_sparse_system.h"

namespace dvio {

struct ReducedSystem {
  std::vector<Key> keys;      // kept variables, in the system's order
  std::vector<int> offsets;   // offset of each kept variable in H/b
  std::vector<int> dims;
  Eigen::MatrixXd H;
  Eigen::VectorXd b;          // same sign convention as BlockSparseSystem::rhs() (b = -J^T e)
};

// After system.Linearize(values). Keys not in the system (constant) are an error.
ReducedSystem SchurComplement(const BlockSparseSystem& system, const std::vector<Key>& eliminate);

// The same on a dense symmetric H, eliminating the scalar indices `eliminate`.
void SchurComplement(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                     const std::vector<int>& eliminate, Eigen::MatrixXd* H_reduced,
                     Eigen::VectorXd* b_reduced);

}  // namespace dvio
