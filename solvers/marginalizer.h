// Marginalization by the Schur complement (PAPER.md eq. 19; DSO, Engel et al. TPAMI 2018,
// sec. 2.3; Sibley et al., "Sliding window filter", JFR 2010).
//
// To remove a set of variables M from a factor graph: every factor touching M is
// linearized at the current estimate (whitened, robust-reweighted, with its own
// first-estimate Jacobian if it has one, graph/factor.h), giving over M and its
// neighbours K the Gauss-Newton system
//     H = sum J^T J,   b = sum J^T r     (cost ~ c + b^T dx + 0.5 dx^T H dx)
// ordered [M, K]. Eliminating M:
//     H_K = H_KK - H_KM H_MM^+ H_MK,     b_K = b_K - H_KM H_MM^+ b_M
// (H_MM^+ the pseudo-inverse: removed directions that no factor constrains are dropped and
// counted, not inverted), which becomes ONE MarginalPriorFactor on K linearized at the
// current estimate of K (factors/marginal_prior_factor.h). Factors not touching M are
// kept unchanged.
//
// The Schur complement is SchurComplementDense (solvers/schur_complement.h), with the
// pseudo-inverse so that free directions of the removed states are dropped, not inverted.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/factors/marginal_prior_factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/solvers/schur_complement.h"

namespace dvio {

// A dense Gauss-Newton system over an ordered list of keys.
struct DenseLinearSystem {
  std::vector<Key> keys;     // the ordering
  std::vector<int> offsets;  // column offset of each key
  std::vector<int> dims;     // tangent dim of each key
  Eigen::MatrixXd H;         // sum J^T J (whitened, reweighted)
  Eigen::VectorXd b;         // sum J^T r (the cost gradient)
  double cost = 0.0;         // sum of factor costs 0.5 rho(|S r|^2) at the values
  int dim() const { return static_cast<int>(b.size()); }
  // Offset of a key, or -1 if it is not in the ordering.
  int OffsetOf(Key key) const;
};

// Linearizes `factors` at `values` into a dense system over `ordering` (every key of
// every factor must be in it: std::invalid_argument naming the factor and key otherwise;
// with hold_others_constant, keys outside the ordering are held constant instead).
// Non-finite residuals or Jacobians throw std::runtime_error naming the factor.
DenseLinearSystem LinearizeDense(const std::vector<std::shared_ptr<const Factor>>& factors,
                                 const Values& values, const std::vector<Key>& ordering,
                                 bool hold_others_constant = false);

// LinearizeDense's per-factor buffers, kept by a caller that linearizes repeatedly.
struct DenseLinearizeScratch {
  std::vector<double> residual, jacobians;
  std::vector<double*> jacobian_ptrs;
  std::vector<int> columns, dims;
  Eigen::VectorXd prior_gradient;
};
// The same system into *sys, reusing its storage and the scratch's: no allocation once the
// ordering's dimension repeats (the backend window's every linearization).
void LinearizeDense(const std::vector<std::shared_ptr<const Factor>>& factors,
                    const Values& values, const std::vector<Key>& ordering,
                    DenseLinearSystem* sys, DenseLinearizeScratch* scratch,
                    bool hold_others_constant = false);

struct MarginalizerOptions {
  // Relative eigenvalue tolerance for the pseudo-inverse of H_MM and for the rank of the
  // resulting prior (MarginalPriorFactor::FromHessian) [-].
  double rank_tolerance = 1e-12;
  // Eigenvalues of the reduced Hessian below absolute_tolerance * max|H| (H before the
  // Schur complement) are rounding noise: dropped, and never reported as indefinite [-].
  // This must stay at the rounding level (~n eps): a VIO window spans 1e11 (IMU, bias
  // random walk) down to ~1 (weakly observed biases, velocities, the gauge), and the 1e-10
  // once used here dropped those real directions (issue 6: V1_01 window ATE 0.080 m ->
  // 0.169 m, 27 m drift with 10x IMU noise). Observed rounding on V1_01: negative
  // eigenvalues down to -6e-16 max|H|.
  double absolute_tolerance = 1e-14;

  template <typename V>
  void VisitFields(V& v) {
    v("rank_tolerance", rank_tolerance, "-", "relative eigenvalue tolerance of the pseudo-inverse and the prior's rank",
      opt::Min(0));
    v("absolute_tolerance", absolute_tolerance, "-", "reduced-Hessian eigenvalues below this x max|H| are rounding",
      opt::Min(0));
  }
};

struct MarginalizationResult {
  // The prior on the neighbours, or nullptr if the removed variables had no neighbour or
  // the reduced Hessian is zero.
  std::shared_ptr<MarginalPriorFactor> prior;
  std::vector<Key> neighbour_keys;           // keys of the prior (sorted)
  std::vector<size_t> marginalized_factors;  // indices into the input graph
  FactorGraph remaining;                     // untouched factors, then the prior
  int eliminated_rank = 0;                   // rank of H_MM
  int eliminated_dim = 0;                    // total tangent dim of the removed keys
};

// Removes `keys_to_remove` (each must be in `values`) from `graph`. Throws
// std::invalid_argument if a key to remove is not in values.
// prior_linearization_point (optional, for first-estimate Jacobians): the prior's x0 for
// each neighbour key it holds (the others: `values`). The quadratic is the same, only
// re-expressed about x0: b0 = b - H d with d = [Local(x0_k, x_k)], so that the prior's
// gradient at `values` is still b. The caller's factors should then be linearized at the
// same x0 (FirstEstimateFactor) for the nullspace to be preserved.
// `workspace` (optional): buffers kept by a caller that marginalizes every frame (the
// touching factors, the ordering, the dense system); the result is the same.
struct MarginalizeWorkspace {
  std::vector<Key> removed, neighbours, ordering;
  std::vector<std::shared_ptr<const Factor>> touching;
  DenseLinearSystem sys;
  DenseLinearizeScratch linearize_scratch;
};
MarginalizationResult Marginalize(const FactorGraph& graph, const Values& values,
                                  const std::vector<Key>& keys_to_remove,
                                  const MarginalizerOptions& options = {},
                                  const Values* prior_linearization_point = nullptr,
                                  MarginalizeWorkspace* workspace = nullptr);

}  // namespace dvio
