// The one trust-region / Gauss-Newton core of dvio (issue 18): iteration, Levenberg-Marquardt
// damping and its update, acceptance by gain ratio, step extension, stopping rules with a
// stationarity check, optional geodesic acceleration, per-iteration summary. A problem
// supplies only what is its own (TrustRegionProblem): how it linearizes, how it solves the
// damped system (generic block-sparse Cholesky with lagged factorization/PCG, a dense
// LDLT, a Schur-reduced system, ...), how it applies a step and evaluates the cost. The
// structure follows Ceres' TrustRegionMinimizer (a minimizer over interchangeable linear
// solvers); the algorithms are:
//
// Damping (Marquardt 1963; Madsen, Nielsen, Tingleff 2004, sec. 3.2): the step solves
//   (H + lambda D) dx = b,   b = -J^T r (the Gauss-Newton right-hand side, -gradient),
// with D a diagonal scaling clamped to [min_diagonal, max_diagonal]:
//   scaling = kMarquardt: D = diag(H) at the current iterate (Ceres' choice);
//   scaling = kMore:      D = max over all iterations so far of diag(H) (Moré 1978, "The
//                         Levenberg-Marquardt algorithm: implementation and theory": the
//                         running maximum of the squared column norms of J, which keeps a
//                         parameter whose column has vanished from taking huge steps).
// A step is accepted when rho = (cost - cost_new) / (model decrease) > min_gain_ratio; then
// lambda *= max(1/3, 1 - (2 rho - 1)^3), nu = 2; otherwise lambda *= nu, nu *= 2.
// Gauss-Newton (algorithm = kGaussNewton) takes every step undamped (lambda = 0).
//
// Stopping, checked in this order every iteration (Ceres' definitions):
//   gradient:   max_i |g_i| <= gradient_tolerance                      -> converged
//   step:       |dx| <= parameter_tolerance * (|x| + parameter_tolerance) -> converged
//               (|x|: TrustRegionProblem::StateNorm, e.g. the ambient parameter norm)
//   cost:       |cost - cost_new| <= function_tolerance * cost (on a computed step) -> converged
//   no progress: lambda > max_lambda                                   -> not converged
//   iterations: max_iterations reached                                 -> not converged
// Stationarity (More, Garbow, Hillstrom, MINPACK-1 (1980) gtol test): a step or cost stop is
// a "converged" verdict only at a stationary point, measured scale-free as the largest cosine
// between the residual vector and a column of J,
//   s = max_i |g_i| / (sqrt(H_ii) sqrt(2 cost))   (0 if the cost is 0),
// s <= stationarity_tolerance (or cost <= zero_cost_fraction * initial cost). Elsewhere the step / cost test is ignored: LM keeps
// iterating (a tiny step still gets tried, rejections raise lambda), and the run ends
// either converged at a stationary point or with "no progress" (lambda > max_lambda) /
// max_iterations, never "converged" at a non-stationary point.
// stationarity_tolerance <= 0 switches the check off.
//
// Step extension (LM only): after an accepted step dx whose cost along alpha dx, fitted by
// the parabola through f(0), f'(0) = -b^T dx and f(1), is minimal at alpha* > 1.2, try
// alpha = min(alpha*, max_step_extension) and keep it if the cost is lower.
//
// Geodesic acceleration (Transtrum & Sethna 2012, "Improvements to the Levenberg-Marquardt
// algorithm for nonlinear least-squares minimization", LM only, if the problem provides
// TrustRegionProblem::SecondDirectionalRhs): the step is dx + a/2 with
//   (H + lambda D) a = -J^T r_vv,  r_vv = the second directional derivative of the residual
// along v = dx. If 2|a|_D / |dx|_D > max_acceleration_ratio (|.|_D the D-scaled norm) the
// step is rejected (lambda grows): a step along which the residual curves strongly is too
// long for the linear model. A problem returns false from SecondDirectionalRhs when its r_vv
// is at rounding level (a finite difference near the solution), and the plain step is used.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dvio/config/options.h"

namespace dvio {

struct TrustRegionOptions {
  enum class Algorithm { kLevenbergMarquardt, kGaussNewton };
  // kShiftedDiagonal: D = 1 + diag(H), unclamped (the backend window's damping).
  // kDiagonal: D = diag(H), unclamped (H_ii (1 + lambda): the frontend's coarse tracker,
  // monocular initializer and photometric BA; a zero diagonal entry stays undamped).
  // YAML scaling: marquardt, more, shifted, unclamped.
  enum class Scaling { kMarquardt, kMore, kShiftedDiagonal, kDiagonal };
  // kNielsen: the update above. kMultiplicative: a rejected step sets lambda = lambda *
  // lambda_increase (lambda_restart from 0), an accepted one lambda /= lambda_decrease, and a
  // lambda below lambda_restart becomes 0 (undamped Gauss-Newton again); initial_lambda may
  // be 0 (start undamped). kMultiplicativeClamped: a rejected step sets lambda *=
  // lambda_increase, an accepted one lambda = max(min_lambda, lambda / lambda_decrease)
  // (the frontend's x4 / x0.5 with a floor; lambda never reaches 0).
  enum class DampingUpdate { kNielsen, kMultiplicative, kMultiplicativeClamped };
  // kGainRatio: rho > min_gain_ratio. kCostNonIncrease: cost_new <= cost (1 + s) + s with
  // s = acceptance_slack (any step that does not raise the cost beyond rounding); the cost
  // test then applies to accepted steps only. kCostDecrease: cost_new < cost, strictly (a
  // problem may define its cost as it compares, e.g. the tracker's mean energy per residual);
  // the cost test then applies to accepted steps only, as for kCostNonIncrease.
  enum class Acceptance { kGainRatio, kCostNonIncrease, kCostDecrease };
  Algorithm algorithm = Algorithm::kLevenbergMarquardt;
  int max_iterations = 100;                // [iterations]
  double function_tolerance = 1e-6;        // relative cost decrease [-] (< 0: off)
  double gradient_tolerance = 1e-10;       // max-norm of the gradient [cost units / tangent unit]
  double parameter_tolerance = 1e-8;       // relative step [-]
  // (gradient_tolerance / parameter_tolerance < 0: that test is off.)
  // Largest cosine between the residual and a column of J at which a step / cost stop is
  // "converged" (see above) [-]; <= 0: no check (a step / cost stop is always converged).
  // 1e-3 leaves every pose-graph benchmark result and iteration count as it was without the
  // check (at 1e-6 torus3D took 62 iterations instead of 18 for a 1e-5 lower cost); NIST
  // uses 1e-6 (NistOptimizerOptions).
  double stationarity_tolerance = 1e-3;
  // A cost below this fraction of the initial cost is a zero-residual fit and counts as
  // stationary: the residual is rounding there, and so is its cosine with J (NIST
  // Lanczos1: 135 -> 7e-26) [-].
  double zero_cost_fraction = 1e-20;
  double initial_lambda = 1e-4;            // LM damping (Ceres: 1 / initial_trust_region_radius)
  double min_lambda = 1e-32;               // [-]
  double max_lambda = 1e16;                // beyond this LM gives up [-]
  double min_gain_ratio = 1e-3;            // accept a step above this gain ratio [-]
  Scaling scaling = Scaling::kMarquardt;   // D of the damping (see above)
  double min_diagonal = 1e-6;              // clamp of D [-]
  double max_diagonal = 1e32;
  // Step extension (see above); off: plain LM.
  bool step_extension = true;
  double max_step_extension = 4.0;         // [-]
  // Bounded step growth (the trust-region radius update of Moré 1978 / MINPACK, radius =
  // this factor times the last accepted step, in the D-scaled norm |sqrt(D) dx|): a longer
  // step raises lambda (lambda *= 2 |dx|_D / radius, re-solved, up to 30 times) until it
  // fits. Keeps one lucky step from throwing a parameter onto a plateau where its column of
  // J vanishes (NIST BoxBOD, MGH17 from start 1) [-]; 0: unbounded.
  double max_step_growth = 0.0;
  // Relative step bound (problems with TrustRegionProblem::ParameterMagnitudes): every
  // coordinate moves by at most max_relative_step * max(|x_i|, relative_step_floor) per
  // step, lambda raised until it does (as above). A unit-free bound: a parameter can at
  // most double or vanish in one step at 1, so the linear parameters of a model get fitted
  // before a nonlinear one whose column is tiny flies onto a plateau (NIST MGH17 start 1:
  // exp(-b5 x) with b5 2 -> 122 in one step, where its column is zero) [-]; 0: unbounded.
  double max_relative_step = 0.0;
  double relative_step_floor = 1e-6;       // [parameter units]
  // Geodesic acceleration (see above); ignored by problems without second derivatives.
  bool geodesic_acceleration = false;
  double max_acceleration_ratio = 0.75;    // 2|a|_D / |dx|_D [-] (Transtrum & Sethna: 0.75)
  // Finite-difference step of r_vv along h v, as a fraction of the step v [-] (Transtrum &
  // Sethna: 0.1); used by problems that difference their residuals.
  double acceleration_difference_step = 0.1;
  DampingUpdate damping_update = DampingUpdate::kNielsen;
  double lambda_increase = 10.0;           // [-] (kMultiplicative)
  double lambda_decrease = 10.0;           // divisor [-] (kMultiplicative)
  double lambda_restart = 1e-6;            // [-] (kMultiplicative)
  Acceptance acceptance = Acceptance::kGainRatio;
  double acceptance_slack = 1e-12;         // [-] (kCostNonIncrease)
  // Further stops, 0 = off. model_decrease_tolerance: converged when the undamped model
  // predicts a decrease b^T dx - dx^T H dx / 2 below this fraction of the cost, after an
  // accepted step or on a rejected undamped one (nothing left to gain) [-].
  double model_decrease_tolerance = 0.0;
  // step_max_norm_tolerance: converged after an accepted step with max_i |dx_i| below it
  // [tangent units].
  double step_max_norm_tolerance = 0.0;
  // > 0: max_iterations counts accepted steps, and after this many rejected steps in a row
  // the run ends, converged if the last step's max_i |dx_i| < rejected_step_tolerance
  // (rounding stops the descent at the minimum), else "no descent step found".
  int max_consecutive_rejections = 0;
  double rejected_step_tolerance = 1e-5;   // [tangent units]
  // > 0: after every evaluated step, accepted or rejected, the run ends (converged) when
  // TrustRegionProblem::StepNorm(dx) (default |dx|_2) is below it; checked after the damping
  // update and before the max_lambda stop (the frontend loops' `|inc| < eps: break`)
  // [tangent units]. 0: off.
  double step_norm_tolerance = 0.0;
  // true: a failed linear solve (or a non-finite step) ends the run (not converged); false:
  // LM raises lambda and tries again (Gauss-Newton always ends).
  bool stop_on_solver_failure = false;
  bool verbose = false;                    // print each iteration's summary to std::cout

  // The field list (config/options.h): YAML keys, units, documentation, rules.
  template <typename V>
  void VisitFields(V& v) {
    v("algorithm", algorithm, "", "lm (Levenberg-Marquardt) or gn (Gauss-Newton)",
      opt::Names<Algorithm>{{{"lm", Algorithm::kLevenbergMarquardt}, {"gn", Algorithm::kGaussNewton}}});
    v("max_iterations", max_iterations, "iterations", "", opt::Min(0));
    v("function_tolerance", function_tolerance, "-", "relative cost decrease stop, < 0: off");
    v("gradient_tolerance", gradient_tolerance, "cost/tangent unit", "max-norm of the gradient stop, < 0: off");
    v("parameter_tolerance", parameter_tolerance, "-", "relative step stop, < 0: off");
    v("stationarity_tolerance", stationarity_tolerance, "-",
      "largest cosine(residual, column of J) of a converged stop, <= 0: no check");
    v("zero_cost_fraction", zero_cost_fraction, "-", "a cost below this fraction of the initial is a zero-residual fit",
      opt::Min(0));
    v("initial_lambda", initial_lambda, "-", "first LM damping", opt::Min(0));
    v("min_lambda", min_lambda, "-", "", opt::Min(0));
    v("max_lambda", max_lambda, "-", "beyond this LM gives up", opt::Above(0));
    v("min_gain_ratio", min_gain_ratio, "-", "accept a step above this gain ratio (gain_ratio acceptance)");
    v("scaling", scaling, "", "D of the damping",
      opt::Names<Scaling>{{{"marquardt", Scaling::kMarquardt},
                           {"more", Scaling::kMore},
                           {"shifted", Scaling::kShiftedDiagonal},
                           {"unclamped", Scaling::kDiagonal}}});
    v("min_diagonal", min_diagonal, "-", "clamp of D", opt::Above(0));
    v("max_diagonal", max_diagonal, "-", "clamp of D", opt::Above(0));
    v("step_extension", step_extension, "", "extend an accepted step along its direction");
    v("max_step_extension", max_step_extension, "-", "", opt::Min(1));
    v("max_step_growth", max_step_growth, "-", "step bound: this times the last accepted step (D-norm), 0: unbounded",
      opt::Min(0));
    v("max_relative_step", max_relative_step, "-", "per-coordinate step bound relative to |x_i|, 0: unbounded",
      opt::Min(0));
    v("relative_step_floor", relative_step_floor, "parameter units", "floor of |x_i| in that bound", opt::Above(0));
    v("geodesic_acceleration", geodesic_acceleration, "", "second-order correction (problems with r_vv)");
    v("max_acceleration_ratio", max_acceleration_ratio, "-", "2|a|_D / |dx|_D bound", opt::Above(0));
    v("acceleration_difference_step", acceleration_difference_step, "-",
      "finite-difference step of r_vv, fraction of the step", opt::Above(0));
    v("damping_update", damping_update, "", "how lambda changes after a step",
      opt::Names<DampingUpdate>{{{"nielsen", DampingUpdate::kNielsen},
                                 {"multiplicative", DampingUpdate::kMultiplicative},
                                 {"multiplicative_clamped", DampingUpdate::kMultiplicativeClamped}}});
    v("lambda_increase", lambda_increase, "-", "factor on a rejected step (multiplicative)", opt::Above(1));
    v("lambda_decrease", lambda_decrease, "-", "divisor on an accepted step (multiplicative)", opt::Above(1));
    v("lambda_restart", lambda_restart, "-", "below this lambda becomes 0 (multiplicative)", opt::Above(0));
    v("acceptance", acceptance, "", "which steps are accepted",
      opt::Names<Acceptance>{{{"gain_ratio", Acceptance::kGainRatio},
                              {"cost_non_increase", Acceptance::kCostNonIncrease},
                              {"cost_decrease", Acceptance::kCostDecrease}}});
    v("acceptance_slack", acceptance_slack, "-", "relative + absolute cost rise allowed (cost_non_increase)",
      opt::Min(0));
    v("model_decrease_tolerance", model_decrease_tolerance, "-",
      "converged when the undamped model decrease is below this fraction of the cost, 0: off", opt::Min(0));
    v("step_max_norm_tolerance", step_max_norm_tolerance, "tangent units",
      "converged after an accepted step with max|dx_i| below this, 0: off", opt::Min(0));
    v("max_consecutive_rejections", max_consecutive_rejections, "steps",
      "> 0: end after this many rejected steps in a row", opt::Min(0));
    v("rejected_step_tolerance", rejected_step_tolerance, "tangent units",
      "... converged if the last step was below this", opt::Min(0));
    v("step_norm_tolerance", step_norm_tolerance, "tangent units", "converged when StepNorm(dx) is below this, 0: off",
      opt::Min(0));
    v("stop_on_solver_failure", stop_on_solver_failure, "", "a failed linear solve ends the run");
    v("verbose", verbose, "", "print each iteration's summary");
  }
};
// Cross-field checks (config/options.h): ValidateTrustRegionOptions.
void ValidateOptions(const TrustRegionOptions& options);

// Throws std::invalid_argument naming the option if `options` is not usable.
void ValidateTrustRegionOptions(const TrustRegionOptions& options);

// The policy of DSO-style photometric LM loops (the frontend's tracker, initializer and
// window BA): D = diag(H) unclamped, lambda *= lambda_increase on a rejected step and
// lambda = max(min_lambda, lambda / lambda_decrease) on an accepted one, a step is accepted
// only if the cost decreases, lambda > max_lambda or a failed solve ends the run; no
// gradient, parameter, stationarity or cost stop and no step extension: each caller adds
// its own stop (step_norm_tolerance, function_tolerance).
struct MultiplicativeLmPolicy {
  int max_iterations = 100;     // [iterations]
  double initial_lambda = 0.0;  // [-]
  double lambda_decrease = 2.0; // divisor on an accepted step [-]
  double lambda_increase = 4.0; // factor on a rejected step [-]
  double min_lambda = 0.0;      // floor [-]
  double max_lambda = 1e6;      // beyond this the run ends [-]
};
TrustRegionOptions MultiplicativeLmOptions(const MultiplicativeLmPolicy& policy);

// The documented YAML of the trust-region options (config/options_yaml.h).
std::string TrustRegionOptionsYaml(const TrustRegionOptions& options);
// Reads a YAML file holding trust-region options only (ParseError naming file, line, key).
TrustRegionOptions LoadTrustRegionOptions(const std::string& yaml_path);

struct IterationSummary {
  int iteration = 0;
  double cost = 0;            // before the step
  double cost_change = 0;     // cost - cost_new (0 if no step was computed)
  double gradient_max_norm = 0;
  double stationarity = 0;    // the cosine s above at the iterate (not printed by Line)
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
  bool accelerated = false;   // the geodesic acceleration was added to the step
  double iteration_time_s = 0;
  double cumulative_time_s = 0;
};

struct TrustRegionSummary {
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

// What a problem supplies. The core calls, per iteration: (Rhs, HessianDiagonal at the
// current linearization) -> SolveDamped -> EvaluateCandidate (1-3 times) -> AcceptCandidate +
// Linearize on an accepted step.
class TrustRegionProblem {
 public:
  virtual ~TrustRegionProblem() = default;
  virtual int NumParameters() const = 0;          // tangent dimension
  // Linearizes at the current state and returns its cost (sum of 0.5 rho(|r|^2)).
  virtual double Linearize() = 0;
  // b = -J^T r at the last linearization (the cost gradient is -b).
  virtual const Eigen::VectorXd& Rhs() const = 0;
  // diag(H) = diag(J^T J) at the last linearization.
  virtual void HessianDiagonal(Eigen::VectorXd* diagonal) const = 0;
  // Solves (H + diag(damping)) dx = rhs (damping == nullptr: undamped). Returns false if the
  // linear solver failed (message: LinearSolverMessage). *residual_dot = dx^T (rhs - A dx)
  // for an inexact (iterative) solve, 0 for a direct one. May fill the solver fields of
  // `it` (factorize_time_s, pcg_iterations, pcg_wasted_iterations, factorized). it->lambda
  // is the lambda of `damping` (damping = lambda D): with Scaling::kDiagonal a problem may
  // form H_ii + damping_i as the one product H_ii (1 + lambda) (the frontend loops'
  // arithmetic, bit for bit; equal to the sum to rounding).
  virtual bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs,
                           Eigen::VectorXd* dx, double* residual_dot, IterationSummary* it) = 0;
  virtual std::string LinearSolverMessage() const { return ""; }
  // Cost at the current state retracted by `step`, kept in candidate slot 0 or 1 (not
  // finite: the step is rejected).
  virtual double EvaluateCandidate(const Eigen::VectorXd& step, int slot) = 0;
  // The candidate of `slot` becomes the current state (Linearize follows).
  virtual void AcceptCandidate(int slot) = 0;
  // Norm of the current state's parameters for the relative step test.
  virtual double StateNorm() const = 0;
  // |x_i| per tangent coordinate (vector parameters), for max_relative_step. False: no
  // meaningful magnitudes (e.g. rotations); the bound is then off.
  virtual bool ParameterMagnitudes(Eigen::VectorXd* /*magnitudes*/) const { return false; }
  // The undamped model decrease b^T dx - dx^T H dx / 2 of a step by the problem's own
  // arithmetic (model_decrease_tolerance). False: the core's (equal up to rounding).
  virtual bool UndampedModelDecrease(const Eigen::VectorXd& /*dx*/, double* /*decrease*/) const {
    return false;
  }
  // The norm step_norm_tolerance compares (e.g. of the pose block only).
  virtual double StepNorm(const Eigen::VectorXd& dx) const { return dx.norm(); }
  // After an accepted step: its relative cost decrease (e.g. an inexact solver's forcing).
  virtual void StepAccepted(double /*relative_cost_decrease*/) {}
  // Geodesic acceleration: *rhs = -J^T r_vv for the second directional derivative r_vv of
  // the (whitened) residual along v at the current state. False: not supported, or r_vv is
  // not resolved above rounding (the core then takes the plain step). A non-finite *rhs
  // (the residual is not finite along v) rejects the step.
  virtual bool SecondDirectionalRhs(const Eigen::VectorXd& /*v*/, Eigen::VectorXd* /*rhs*/) {
    return false;
  }
};

// The core's per-run vectors, kept by a caller that minimizes again and again (the backend
// window every frame): their storage is reused while the problem's dimension repeats.
struct TrustRegionWorkspace {
  Eigen::VectorXd dx, diag, damping, h_diag, running_max;
  Eigen::VectorXd accel, accel_rhs, accel_step, magnitude, extended_step;
};

class TrustRegionMinimizer {
 public:
  explicit TrustRegionMinimizer(TrustRegionOptions options);
  // Minimizes from the problem's current state (left at the best point found).
  TrustRegionSummary Minimize(TrustRegionProblem* problem) const;
  // The same run with the workspace's vectors, into *summary (overwritten; its iteration
  // list and termination string keep their capacity): no allocation of its own once the
  // dimension and the iteration count have been seen.
  void Minimize(TrustRegionProblem* problem, TrustRegionWorkspace* workspace,
                TrustRegionSummary* summary) const;

 private:
  TrustRegionOptions options_;
};

}  // namespace dvio
