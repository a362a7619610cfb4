// Linear solvers for the symmetric positive (semi-)definite normal equations H x = b that
// Gauss-Newton / Levenberg-Marquardt produce (graph/block_sparse_system.h), behind one
// interface: Analyze(pattern) once, then Factorize(values) and Solve(b) every iteration.
//
//  * DenseLdltSolver: Eigen's LDLT of the dense H (robust pivoted Cholesky; O(n^3), small
//    problems, tests, reference).
//  * CholmodSolver: CHOLMOD supernodal or simplicial Cholesky (Chen, Davis, Hager,
//    Rajamanickam 2008, "Algorithm 887: CHOLMOD"). The fill-reducing ordering is computed
//    on the VARIABLE (block) graph (CholmodOptions::ordering), postordered and expanded to
//    scalars; Analyze builds the permuted matrix P H P^T once, in the layout CHOLMOD
//    factorizes in natural order without transposes or allocations (lower triangle for
//    supernodal, upper for simplicial), and every Factorize only gathers H's values into it
//    through a fixed map; Solve permutes b and x.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dvio/graph/block_sparse_system.h"

namespace dvio {

enum class LinearSolverStatus { kOk, kNotPositiveDefinite, kFailed };
const char* ToString(LinearSolverStatus status);

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  // Symbolic phase for a CSC pattern whose upper triangle (row <= column) is read.
  virtual LinearSolverStatus Analyze(const SparsityPattern& pattern) = 0;
  // Numeric factorization of the matrix with the analyzed pattern and these CSC values.
  virtual LinearSolverStatus Factorize(const double* values) = 0;
  // x = H^-1 b with the last successful factorization (x, b of size n; may not alias).
  virtual LinearSolverStatus Solve(const double* b, double* x) = 0;
  virtual std::string Name() const = 0;
  // How many Solve calls cost as much as one Factorize (0: unknown; a fixed, measured
  // model, never a timing, so that the optimizer's path is deterministic). The optimizer
  // uses it to decide whether a lagged factorization is worth reusing as a preconditioner.
  virtual double SolvesPerFactorization() const { return 0.0; }
  // A message for the last non-kOk status.
  const std::string& message() const { return message_; }

 protected:
  std::string message_;
};

// "dense", "cholmod" (CholmodOptions defaults), or variants for experiments:
// "cholmod_simplicial", "cholmod_supernodal", "cholmod_amd", "cholmod_supernodal_metis", ...
// Throws std::invalid_argument otherwise.
std::unique_ptr<LinearSolver> MakeLinearSolver(const std::string& name);
// "" if MakeLinearSolver knows `name`, else why not (the options' check: an unknown name is
// an error at load, not at the first solve).
std::string LinearSolverNameProblem(const std::string& name);

class DenseLdltSolver final : public LinearSolver {
 public:
  DenseLdltSolver();
  ~DenseLdltSolver() override;
  LinearSolverStatus Analyze(const SparsityPattern& pattern) override;
  LinearSolverStatus Factorize(const double* values) override;
  LinearSolverStatus Solve(const double* b, double* x) override;
  std::string Name() const override { return "dense"; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct CholmodOptions {
  // Fill-reducing ordering of the block graph: "best" (AMD; if the factor is dense enough
  // that flops dominate, i.e. flops/nnz(L) > dense_ratio, also CHOLMOD's nested dissection,
  // keeping the one with fewer non-zeros in L; METIS is not tried: on the SE-Sync graphs it
  // wins only on torus3D, by 7% of the flops, and its analysis costs about as much as the
  // flops it saves over dvio's few factorizations), "amd", "metis", "nesdis".
  std::string ordering = "best";
  // "auto": supernodal when flops/nnz(L) > dense_ratio, else simplicial (measured on the
  // SE-Sync pose graphs with ATLAS BLAS: simplicial wins on 2D graphs and parking-garage,
  // supernodal on sphere/torus); "supernodal"; "simplicial".
  std::string factorization = "auto";
  double dense_ratio = 100.0;   // flops / nnz(L) [-]
  // Relaxed supernodal amalgamation (CHOLMOD's Common->nrelax / zrelax, on scalar columns):
  // a supernode of ns columns absorbs its child while ns <= nrelax[0], or ns <= nrelax[1]
  // with a fraction of new zeros < zrelax[0], ... (cholmod_core.h). CHOLMOD's defaults.
  std::array<size_t, 3> nrelax = {4, 16, 48};
  std::array<double, 3> zrelax = {0.8, 0.1, 0.05};
  // CHOLMOD's nested dissection (nesdis) stops partitioning below this many block nodes.
  int nd_small = 200;
};

class CholmodSolver final : public LinearSolver {
 public:
  explicit CholmodSolver(CholmodOptions options = {});
  ~CholmodSolver() override;
  LinearSolverStatus Analyze(const SparsityPattern& pattern) override;
  LinearSolverStatus Factorize(const double* values) override;
  LinearSolverStatus Solve(const double* b, double* x) override;
  std::string Name() const override { return "cholmod"; }
  double SolvesPerFactorization() const override;
  // Non-zeros of the factor L after Analyze (fill-in diagnostics).
  double factor_nnz() const;
  // Floating-point operations of one numeric factorization (CHOLMOD's estimate).
  double factor_flops() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvio
