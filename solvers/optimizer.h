// Gauss-Newton and Levenberg-Marquardt on a FactorGraph (Nocedal & Wright 2006, ch. 10;
// Madsen, Nielsen, Tingleff 2004, "Methods for non-linear least squares problems", sec. 3.2
// for the damping update). Robust kernels enter through the factors' IRLS reweighting
// (graph/factor.h): each linearization uses weights at the current estimate, so the
// iteration is Gauss-Newton with iteratively reweighted least squares.
//
// LM solves (H + lambda D) dx = b with D = diag(H) clamped to [min_diagonal, max_diagonal]
// (Marquardt's scaling, as Ceres does), accepts a step when the gain ratio
//   rho = (cost - cost_new) / (model decrease)  >  min_gain_ratio,
// then lambda *= max(1/3, 1 - (2 rho - 1)^3), nu = 2; otherwise lambda *= nu, nu *= 2.
// Gauss-Newton takes every step undamped (lambda = 0); if H is not positive definite it
// fails with a message (fix a gauge with constant_keys).
//
// Stopping criteria, checked in this order every iteration (Ceres' definitions):
//   gradient:  max_i |g_i| <= gradient_tolerance          (g = J^T e, the cost gradient)
//   step:      |dx| <= parameter_tolerance * (|x| + parameter_tolerance)
//              (|x|: norm of the stacked ambient parameters, quaternion + translation)
//   cost:      |cost - cost_new| <= function_tolerance * cost   (on a computed step)
//   iterations: max_iterations reached (then converged = false).
#pragma once

#include <iosfwd>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "dvio/graph/factor_graph.h"
#include "dvio/graph/values.h"
#include "dvio/solvers/linear_solver.h"

namespace dvio {

struct OptimizerOptions {
  enum class Algorithm { kLevenbergMarquardt, kGaussNewton };
  Algorithm algorithm = Algorithm::kLevenbergMarquardt;
  std::string linear_solver = "cholmod";   // "cholmod" or "dense"
  int max_iterations = 100;                // [iterations]
  double function_tolerance = 1e-6;        // relative cost decrease [-]
  double gradient_tolerance = 1e-10;       // max-norm of the gradient [cost units / tangent unit]
  double parameter_tolerance = 1e-8;       // relative step [-]
  double initial_lambda = 1e-4;            // LM damping (Ceres: 1 / initial_trust_region_radius)
  double min_lambda = 1e-32;               // [-]
  double max_lambda = 1e16;                // beyond this LM gives up [-]
  double min_gain_ratio = 1e-3;            // accept a step above this gain ratio [-]
  double min_diagonal = 1e-6;              // clamp of D = diag(H) [-]
  double max_diagonal = 1e32;
  bool verbose = false;                    // print each iteration's summary to std::cout
  // Lagged factorization: solve the new damped system by conjugate gradients preconditioned
  // with the PREVIOUS Cholesky factor, to a relative residual of pcg_relative_tolerance,
  // and refactorize only when that would take more than min(pcg_max_iterations,
  // pcg_cost_fraction * the solves one factorization costs) iterations: PCG stops as soon as
  // its observed convergence rate predicts that (after 2 iterations at the earliest), so a
  // failed attempt costs about 4 solves. The gain ratio uses the exact model decrease of
  // the inexact step. Off: factorize always.
  bool reuse_factorization = true;
  // Step extension: after an accepted LM step dx whose cost along alpha * dx, fitted by the
  // parabola through f(0), f'(0) = -b^T dx and f(1), is minimal at alpha* > 1.2, try
  // alpha = min(alpha*, max_step_extension) (one extra cost evaluation) and keep it if the
  // cost is lower. Helps when Gauss-Newton overestimates curvature (chordal pose-graph
  // costs: gain ratios near 2, linear convergence). Off: plain LM.
  bool step_extension = true;
  double max_step_extension = 4.0;         // [-]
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
};

// Reads the keys present in a YAML map (algorithm: lm|gn, linear_solver, max_iterations,
// function_tolerance, ...); unknown keys are an error naming the file. Throws
// std::runtime_error naming the file and line on malformed YAML.
OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path);
void SaveOptimizerOptions(const OptimizerOptions& options, const std::string& yaml_path);

struct IterationSummary {
  int iteration = 0;
  double cost = 0;            // before the step
  double cost_change = 0;     // cost - cost_new (0 if no step was computed)
  double gradient_max_norm = 0;
  double step_norm = 0;
  double lambda = 0;
  double gain_ratio = 0;
  bool step_accepted = false;
  double linear_solver_time_s = 0;   // damping + factorization + solve (incl. PCG)
  double factorize_time_s = 0;       // numeric factorization alone (0 if none)
  double linearize_time_s = 0;       // re-linearization after an accepted step
  double cost_time_s = 0;            // cost evaluations of the candidate (and extension)
  int pcg_iterations = 0;     // 0: direct solve with a fresh factorization
  int pcg_wasted_iterations = 0;     // iterations of a PCG attempt that was abandoned
  bool factorized = false;           // a fresh numeric factorization was done
  double step_scale = 1.0;    // alpha of the step extension (1: plain LM step)
  double iteration_time_s = 0;
  double cumulative_time_s = 0;
};

struct OptimizerSummary {
  std::vector<IterationSummary> iterations;
  double initial_cost = 0;
  double final_cost = 0;
  int num_linearizations = 0;
  int num_factorizations = 0;
  bool converged = false;
  std::string termination;    // which criterion stopped it, or the failure
  double total_time_s = 0;
  // Column header and one line per iteration, as printed by the CLI.
  static std::string Header();
  static std::string Line(const IterationSummary& it);
  std::string Report() const;
};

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
