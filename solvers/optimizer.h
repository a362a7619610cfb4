// Gauss-Newton and Levenberg-Marquardt on a FactorGraph: the trust-region core
// (solvers/trust_region.h: damping, acceptance, step extension, stopping rules, stationarity
// check, per-iteration summary) over the generic block-sparse linearization
// (graph/block_sparse_system.h) and a sparse Cholesky with lagged factorization (below).
// Robust kernels enter through the factors' IRLS reweighting (graph/factor.h): each
// linearization uses weights at the current estimate, so the iteration is Gauss-Newton
// with iteratively reweighted least squares. Gauss-Newton fails with a message if H is not
// positive definite (fix a gauge with constant_keys).
#pragma once

#include <iosfwd>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "dvio/graph/factor_graph.h"
#include "dvio/graph/values.h"
#include "dvio/solvers/linear_solver.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {

// The core's options (trust_region.h: algorithm, tolerances, damping, scaling, step
// extension, ...) and the block-sparse linear solver's.
struct OptimizerOptions : TrustRegionOptions {
  std::string linear_solver = "cholmod";   // "cholmod" or "dense"
  // Lagged factorization: solve the new damped system by conjugate gradients preconditioned
  // with the PREVIOUS Cholesky factor, to a relative residual of pcg_relative_tolerance,
  // and refactorize only when that would take more than min(pcg_max_iterations,
  // pcg_cost_fraction * the solves one factorization costs) iterations: PCG stops as soon as
  // its observed convergence rate predicts that (after 2 iterations at the earliest), so a
  // failed attempt costs about 4 solves. The gain ratio uses the exact model decrease of
  // the inexact step. Off: factorize always.
  bool reuse_factorization = true;
  int pcg_max_iterations = 30;             // [iterations]
  // PCG may take at most this fraction of LinearSolver::SolvesPerFactorization() iterations
  // (one PCG iteration is a solve plus a product with H); it is abandoned earlier when its
  // convergence rate predicts it would need more.
  double pcg_cost_fraction = 0.45;          // [-]
  double pcg_relative_tolerance = 1e-10;   // |b - A x| / |b|
  // Inexact steps (Dembo, Eisenstat, Steihaug 1982, "Inexact Newton methods"): PCG stops at
  // |b - A x| <= eta |b| with eta = the relative cost decrease of the last accepted step,
  // clamped to [pcg_relative_tolerance, pcg_forcing_max]: loose while the cost still falls
  // fast, as tight as the direct solve near convergence. pcg_forcing_max <=
  // pcg_relative_tolerance: always pcg_relative_tolerance.
  double pcg_forcing_max = 1e-2;           // [-]

  template <typename V>
  void VisitFields(V& v) {
    v.Inline(static_cast<TrustRegionOptions&>(*this));
    v("linear_solver", linear_solver, "",
      "dense, or cholmod[_simplicial|_supernodal][_amd|_metis|_nesdis] (solvers/linear_solver.h)",
      opt::Check<std::string>{&LinearSolverNameProblem, "", "cholmod_supernodal_amd"});
    v("reuse_factorization", reuse_factorization, "", "lagged factorization: PCG with the previous factor first");
    v("pcg_max_iterations", pcg_max_iterations, "iterations", "", opt::Min(0));
    v("pcg_cost_fraction", pcg_cost_fraction, "-", "PCG budget as a fraction of one factorization's solves",
      opt::Min(0));
    v("pcg_relative_tolerance", pcg_relative_tolerance, "-", "|b - A x| / |b| of the PCG solve", opt::Above(0));
    v("pcg_forcing_max", pcg_forcing_max, "-", "loosest inexact-Newton forcing term", opt::Min(0));
  }
};

// Cross-field checks: the trust-region options'.
void ValidateOptions(const OptimizerOptions& options);

// Reads the keys present in a YAML map (algorithm: lm|gn, linear_solver, max_iterations,
// function_tolerance, ...; `dvio posegraph --print-config` lists them all); an unknown key,
// a bad value or malformed YAML throws ParseError naming the file, line and key.
OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path);
// The same over `base` (keys absent from the file keep base's values).
OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path, OptimizerOptions base);
// The same from a stream (in memory, e.g. the fuzz target); `name` is the file name its
// "<name>:<line>: ..." errors show.
OptimizerOptions LoadOptimizerOptions(std::istream& in, const std::string& name, OptimizerOptions base);
// The YAML SaveOptimizerOptions writes (LoadOptimizerOptions reads it back to the same options).
std::string OptimizerOptionsYaml(const OptimizerOptions& options);
void SaveOptimizerOptions(const OptimizerOptions& options, const std::string& yaml_path);

using OptimizerSummary = TrustRegionSummary;

class Optimizer {
 public:
  Optimizer(const FactorGraph& graph, OptimizerOptions options,
            std::set<Key> constant_keys = {});
  // Optimizes `values` in place (keys not in the graph are left as they are).
  OptimizerSummary Optimize(Values* values);

 private:
  const FactorGraph& graph_;
  OptimizerOptions options_;
  std::set<Key> constant_keys_;
};

}  // namespace dvio
