// The trust-region / Gauss-Newton core (trust_region.h).
#include "dvio/solvers/trust_region.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "dvio/config/options_yaml.h"

namespace dvio {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Largest cosine between the residual and a column of J (trust_region.h).
double Stationarity(const Eigen::VectorXd& b, const Eigen::VectorXd& h_diag, double cost) {
  if (!(cost > 0)) return 0.0;
  const double r_norm = std::sqrt(2.0 * cost);
  double s = 0;
  for (int i = 0; i < b.size(); ++i) {
    if (h_diag(i) > 0) s = std::max(s, std::abs(b(i)) / (std::sqrt(h_diag(i)) * r_norm));
  }
  return s;
}

}  // namespace

void ValidateTrustRegionOptions(const TrustRegionOptions& o) {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("TrustRegionOptions: " + what);
  };
  if (o.max_iterations < 0) fail("max_iterations must be >= 0");
  if (std::isnan(o.function_tolerance)) fail("function_tolerance must be a number");
  if (std::isnan(o.gradient_tolerance)) fail("gradient_tolerance must be a number");
  if (std::isnan(o.parameter_tolerance)) fail("parameter_tolerance must be a number");
  if (std::isnan(o.stationarity_tolerance)) fail("stationarity_tolerance must be a number");
  if (!(o.zero_cost_fraction >= 0)) fail("zero_cost_fraction must be >= 0");
  const bool multiplicative =
      o.damping_update == TrustRegionOptions::DampingUpdate::kMultiplicative;
  if (o.damping_update == TrustRegionOptions::DampingUpdate::kMultiplicativeClamped &&
      !(o.min_lambda > 0)) {
    fail("damping_update multiplicative_clamped needs min_lambda > 0");
  }
  if (!(o.step_norm_tolerance >= 0)) fail("step_norm_tolerance must be >= 0");
  if (!(o.initial_lambda > 0) && !(multiplicative && o.initial_lambda == 0)) {
    fail("initial_lambda must be > 0 (or 0 with damping_update multiplicative)");
  }
  if (!(o.lambda_increase > 1) || !(o.lambda_decrease > 1) || !(o.lambda_restart > 0)) {
    fail("need lambda_increase > 1, lambda_decrease > 1, lambda_restart > 0");
  }
  if (!(o.acceptance_slack >= 0)) fail("acceptance_slack must be >= 0");
  if (!(o.model_decrease_tolerance >= 0) || !(o.step_max_norm_tolerance >= 0) ||
      !(o.rejected_step_tolerance >= 0) || o.max_consecutive_rejections < 0) {
    fail("model_decrease_tolerance, step_max_norm_tolerance, rejected_step_tolerance and "
         "max_consecutive_rejections must be >= 0");
  }
  if (!(o.min_lambda >= 0) || !(o.max_lambda > o.min_lambda)) {
    fail("need 0 <= min_lambda < max_lambda");
  }
  if (!(o.min_diagonal > 0) || !(o.max_diagonal >= o.min_diagonal)) {
    fail("need 0 < min_diagonal <= max_diagonal");
  }
  if (!(o.max_step_extension >= 1)) fail("max_step_extension must be >= 1");
  if (!(o.max_step_growth >= 0)) fail("max_step_growth must be >= 0");
  if (!(o.max_relative_step >= 0)) fail("max_relative_step must be >= 0");
  if (!(o.relative_step_floor > 0)) fail("relative_step_floor must be > 0");
  if (!(o.max_acceleration_ratio > 0)) fail("max_acceleration_ratio must be > 0");
  if (!(o.acceleration_difference_step > 0)) fail("acceleration_difference_step must be > 0");
}

TrustRegionOptions MultiplicativeLmOptions(const MultiplicativeLmPolicy& p) {
  TrustRegionOptions o;
  o.algorithm = TrustRegionOptions::Algorithm::kLevenbergMarquardt;
  o.max_iterations = p.max_iterations;
  o.scaling = TrustRegionOptions::Scaling::kDiagonal;
  o.damping_update = TrustRegionOptions::DampingUpdate::kMultiplicativeClamped;
  o.acceptance = TrustRegionOptions::Acceptance::kCostDecrease;
  o.initial_lambda = p.initial_lambda;
  o.lambda_decrease = p.lambda_decrease;
  o.lambda_increase = p.lambda_increase;
  o.min_lambda = p.min_lambda;
  o.max_lambda = p.max_lambda;
  o.stop_on_solver_failure = true;
  o.function_tolerance = -1;
  o.gradient_tolerance = -1;
  o.parameter_tolerance = -1;
  o.stationarity_tolerance = 0;
  o.step_extension = false;
  return o;
}

void ValidateOptions(const TrustRegionOptions& options) { ValidateTrustRegionOptions(options); }

std::string TrustRegionOptionsYaml(const TrustRegionOptions& options) { return OptionsToYaml(options); }

TrustRegionOptions LoadTrustRegionOptions(const std::string& yaml_path) {
  return LoadOptionsFile<TrustRegionOptions>(yaml_path);
}

std::string TrustRegionSummary::Header() {
  return "iter          cost     cost_change   |gradient|        |step|       lambda   "
         "gain_ratio  accepted  solve_s  fact_s  lin_s  pcg  waste  scale    iter_s   total_s";
}

std::string TrustRegionSummary::Line(const IterationSummary& it) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%4d %13.6e %15.6e %12.4e %13.4e %12.4e %12.4e  %8s %8.4f %7.4f %6.4f %4d %6d "
                "%5.2f %9.4f %9.4f",
                it.iteration, it.cost, it.cost_change, it.gradient_max_norm, it.step_norm,
                it.lambda, it.gain_ratio, it.step_accepted ? "yes" : "no",
                it.linear_solver_time_s, it.factorize_time_s, it.linearize_time_s,
                it.pcg_iterations, it.pcg_wasted_iterations, it.step_scale, it.iteration_time_s,
                it.cumulative_time_s);
  return buf;
}

std::string TrustRegionSummary::Report() const {
  std::ostringstream os;
  os << Header() << "\n";
  for (const auto& it : iterations) os << Line(it) << "\n";
  os.precision(10);
  os << "initial cost " << initial_cost << ", final cost " << final_cost << ", "
     << iterations.size() << " iterations, " << total_time_s << " s, " << termination;
  return os.str();
}

TrustRegionMinimizer::TrustRegionMinimizer(TrustRegionOptions options)
    : options_(std::move(options)) {
  ValidateTrustRegionOptions(options_);
}

TrustRegionSummary TrustRegionMinimizer::Minimize(TrustRegionProblem* problem) const {
  TrustRegionWorkspace workspace;
  TrustRegionSummary summary;
  Minimize(problem, &workspace, &summary);
  return summary;
}

void TrustRegionMinimizer::Minimize(TrustRegionProblem* problem, TrustRegionWorkspace* workspace,
                                    TrustRegionSummary* summary_out) const {
  const auto t_start = Clock::now();
  const TrustRegionOptions& o = options_;
  const bool lm = o.algorithm == TrustRegionOptions::Algorithm::kLevenbergMarquardt;
  const bool more = o.scaling == TrustRegionOptions::Scaling::kMore;
  const bool check_stationarity = o.stationarity_tolerance > 0;
  TrustRegionSummary& summary = *summary_out;
  summary.iterations.clear();
  summary.initial_cost = summary.final_cost = 0;
  summary.num_linearizations = summary.num_factorizations = 0;
  summary.converged = false;
  summary.total_time_s = 0;
  const int n = problem->NumParameters();
  Eigen::VectorXd& dx = workspace->dx;
  Eigen::VectorXd& diag = workspace->diag;
  Eigen::VectorXd& damping = workspace->damping;
  Eigen::VectorXd& h_diag = workspace->h_diag;
  Eigen::VectorXd& running_max = workspace->running_max;
  Eigen::VectorXd& accel = workspace->accel;
  Eigen::VectorXd& accel_rhs = workspace->accel_rhs;
  Eigen::VectorXd& accel_step = workspace->accel_step;
  Eigen::VectorXd& magnitude = workspace->magnitude;
  dx.resize(n);
  diag.resize(n);
  damping.resize(n);
  h_diag.resize(n);
  running_max.setZero(n);

  double cost = problem->Linearize();
  summary.num_linearizations = 1;
  summary.initial_cost = cost;
  double lambda = o.initial_lambda;
  double nu = 2.0;
  const bool multiplicative = o.damping_update == TrustRegionOptions::DampingUpdate::kMultiplicative;
  const bool clamped = o.damping_update == TrustRegionOptions::DampingUpdate::kMultiplicativeClamped;
  const bool strict_decrease = o.acceptance == TrustRegionOptions::Acceptance::kCostDecrease;
  const bool cost_acceptance =
      strict_decrease || o.acceptance == TrustRegionOptions::Acceptance::kCostNonIncrease;
  const bool shifted = o.scaling == TrustRegionOptions::Scaling::kShiftedDiagonal;
  const bool unclamped = o.scaling == TrustRegionOptions::Scaling::kDiagonal;
  const bool count_accepted = o.max_consecutive_rejections > 0;
  int accepted_steps = 0, rejections_in_a_row = 0;
  auto raise_lambda = [&] {
    if (multiplicative) {
      lambda = lambda > 0 ? lambda * o.lambda_increase : o.lambda_restart;
    } else if (clamped) {
      lambda *= o.lambda_increase;
    } else {
      lambda *= nu;
      nu *= 2;
    }
  };
  auto t_prev = Clock::now();
  summary.termination = "max_iterations reached";
  // A step / cost stop that the stationarity check vetoed (for the final message).
  bool vetoed = false;
  double last_scaled_step = 0;  // |dx|_D of the last accepted step (0: none yet)
  for (int iter = 0; count_accepted || iter < o.max_iterations; ++iter) {
    if (count_accepted && accepted_steps >= o.max_iterations) break;
    const Eigen::VectorXd& b = problem->Rhs();
    IterationSummary it;
    it.iteration = iter;
    it.cost = cost;
    it.lambda = lm ? lambda : 0.0;
    it.gradient_max_norm = n > 0 ? b.cwiseAbs().maxCoeff() : 0.0;
    auto finish = [&](bool stop) {
      const auto now = Clock::now();
      it.iteration_time_s = Seconds(t_prev, now);
      it.cumulative_time_s = Seconds(t_start, now);
      t_prev = now;
      summary.iterations.push_back(it);
      if (o.verbose) std::cout << TrustRegionSummary::Line(it) << std::endl;
      return stop;
    };
    if (it.gradient_max_norm <= o.gradient_tolerance) {
      summary.converged = true;
      summary.termination = "gradient tolerance reached";
      finish(true);
      break;
    }
    if (lm || check_stationarity) problem->HessianDiagonal(&h_diag);
    if (check_stationarity) it.stationarity = Stationarity(b, h_diag, cost);
    const bool stationary = !check_stationarity || it.stationarity <= o.stationarity_tolerance ||
                            cost <= o.zero_cost_fraction * summary.initial_cost;
    if (lm) {
      for (int k = 0; k < n; ++k) {
        double d = h_diag(k);
        if (more) d = running_max(k) = std::max(running_max(k), d);
        d = shifted ? 1.0 + d : unclamped ? d : std::clamp(d, o.min_diagonal, o.max_diagonal);
        diag(k) = d;
        damping(k) = lambda * d;
      }
    }
    const auto t_solve = Clock::now();
    double residual_dot = 0;
    bool ok = problem->SolveDamped(lm ? &damping : nullptr, b, &dx, &residual_dot, &it) &&
              dx.allFinite();
    if (it.factorized) ++summary.num_factorizations;
    // Bounded steps: |dx|_D <= max_step_growth |last accepted dx|_D and |dx_i| <=
    // max_relative_step max(|x_i|, relative_step_floor), both by raising lambda.
    const bool bound_growth = o.max_step_growth > 0 && last_scaled_step > 0;
    const bool bound_relative = o.max_relative_step > 0 && problem->ParameterMagnitudes(&magnitude);
    if (ok && lm && (bound_growth || bound_relative)) {
      const double radius = o.max_step_growth * last_scaled_step;
      for (int k = 0; k < 60 && ok; ++k) {
        double excess = 1.0;  // how far the step is beyond its bound (> 1: too long)
        if (bound_growth) excess = diag.cwiseSqrt().cwiseProduct(dx).norm() / radius;
        if (bound_relative) {
          for (int i = 0; i < n; ++i) {
            const double bound = o.max_relative_step * std::max(magnitude(i), o.relative_step_floor);
            excess = std::max(excess, std::abs(dx(i)) / bound);
          }
        }
        if (excess <= 1.0) break;
        lambda = std::max(lambda, o.min_lambda) * 2.0 * excess;
        damping = lambda * diag;
        it.lambda = lambda;
        IterationSummary solve_info;
        solve_info.lambda = lambda;
        ok = problem->SolveDamped(&damping, b, &dx, &residual_dot, &solve_info) &&
             dx.allFinite();
        if (solve_info.factorized) ++summary.num_factorizations;
      }
    }
    // Geodesic acceleration: the second-order correction of the same damped system.
    bool accel_rejected = false;
    if (ok && lm && o.geodesic_acceleration && problem->SecondDirectionalRhs(dx, &accel_rhs)) {
      double unused = 0;
      IterationSummary solve_info;
      solve_info.lambda = lambda;
      if (!accel_rhs.allFinite()) {
        accel_rejected = true;  // the residual is not even finite a fraction along the step
      } else if (problem->SolveDamped(&damping, accel_rhs, &accel, &unused, &solve_info) &&
                 accel.allFinite()) {
        if (solve_info.factorized) ++summary.num_factorizations;
        const double v_norm = diag.cwiseSqrt().cwiseProduct(dx).norm();
        const double a_norm = diag.cwiseSqrt().cwiseProduct(accel).norm();
        it.accelerated = 2 * a_norm <= o.max_acceleration_ratio * v_norm;
        accel_rejected = !it.accelerated;
      }
    }
    it.linear_solver_time_s = Seconds(t_solve, Clock::now());
    if (!ok) {
      if (!lm || o.stop_on_solver_failure) {
        summary.termination = "linear solver: " + problem->LinearSolverMessage();
        finish(true);
        break;
      }
      raise_lambda();
      if (count_accepted && ++rejections_in_a_row >= o.max_consecutive_rejections) {
        const bool tiny = dx.allFinite() && dx.cwiseAbs().maxCoeff() < o.rejected_step_tolerance;
        summary.converged = tiny && stationary;
        summary.termination = tiny ? "rejected step below rejected_step_tolerance (at the minimum)"
                                   : "no descent step found (linear solver failing)";
        finish(true);
        break;
      }
      if (finish(lambda > o.max_lambda)) {
        summary.termination = "lambda exceeded max_lambda (linear solver failing)";
        break;
      }
      continue;
    }
    it.step_norm = dx.norm();
    const double x_norm = o.parameter_tolerance >= 0 ? problem->StateNorm() : 0.0;
    if (o.parameter_tolerance >= 0 &&
        it.step_norm <= o.parameter_tolerance * (x_norm + o.parameter_tolerance)) {
      if (stationary) {
        summary.converged = true;
        summary.termination = "parameter tolerance reached";
        finish(true);
        break;
      }
      vetoed = true;  // a tiny step at a non-stationary point: try it like any other
    }
    const Eigen::VectorXd* step = &dx;
    if (it.accelerated) {
      accel_step = dx + 0.5 * accel;
      step = &accel_step;
    }
    const auto t_cost = Clock::now();
    // A rejected acceleration rejects the step (Transtrum & Sethna): lambda grows.
    const double new_cost = accel_rejected ? std::numeric_limits<double>::quiet_NaN()
                                           : problem->EvaluateCandidate(*step, 0);
    it.cost_change = cost - new_cost;
    // Model decrease: b^T dx - 0.5 dx^T H dx = 0.5 (b^T dx + dx^T r + lambda dx^T D dx) with
    // r = b - (H + lambda D) dx (zero for a direct solve, the iterative residual otherwise);
    // of the velocity step dx alone when accelerated (Transtrum & Sethna).
    double model = b.dot(dx) + residual_dot;
    if (lm) model += lambda * dx.dot(diag.cwiseProduct(dx));
    model *= 0.5;
    // The undamped model's decrease, for model_decrease_tolerance (the problem's own
    // evaluation if it has one).
    double undamped_model = model;  // = b^T dx - dx^T H dx / 2 for the step dx
    if (o.model_decrease_tolerance > 0) problem->UndampedModelDecrease(dx, &undamped_model);
    it.gain_ratio = model > 0 ? it.cost_change / model : 0.0;
    bool accept;
    if (strict_decrease) {
      accept = std::isfinite(new_cost) && new_cost < cost;
    } else if (cost_acceptance) {
      accept = std::isfinite(new_cost) && new_cost <= cost * (1.0 + o.acceptance_slack) +
                                                         o.acceptance_slack;
    } else {
      accept = !lm || (std::isfinite(new_cost) && it.gain_ratio > o.min_gain_ratio);
    }
    // With cost acceptance the cost test applies to accepted steps only (a rejected step
    // raised the cost; the next, more damped, one may still descend).
    const bool function_converged =
        o.function_tolerance >= 0 && std::isfinite(new_cost) &&
        std::abs(it.cost_change) <= o.function_tolerance * cost &&
        (accept || !cost_acceptance);
    // Model stop: after an accepted step, or on a rejected undamped one (nothing left).
    const bool model_converged =
        o.model_decrease_tolerance > 0 && (accept || lambda == 0.0) &&
        undamped_model <= o.model_decrease_tolerance * cost;
    const bool step_converged = o.step_max_norm_tolerance > 0 && accept &&
                                dx.cwiseAbs().maxCoeff() < o.step_max_norm_tolerance;
    it.step_accepted = accept;
    int slot = 0;
    if (accept && o.step_extension && lm) {
      const double slope = -b.dot(*step);  // f'(0) along the step
      const double curvature = new_cost - cost - slope;
      if (slope < 0 && curvature > 0) {
        const double alpha = std::min(-slope / (2 * curvature), o.max_step_extension);
        if (alpha > 1.2) {
          Eigen::VectorXd& extended = workspace->extended_step;
          extended = alpha * *step;
          const double extended_cost = problem->EvaluateCandidate(extended, 1);
          if (std::isfinite(extended_cost) && extended_cost < new_cost) {
            slot = 1;
            it.step_scale = alpha;
            it.cost_change = cost - extended_cost;
            it.step_norm *= alpha;
          }
        }
      }
    }
    it.cost_time_s = Seconds(t_cost, Clock::now());
    if (accept) {
      ++accepted_steps;
      rejections_in_a_row = 0;
      // Only the step-growth bound reads it (an O(n) pass with square roots otherwise).
      if (o.max_step_growth > 0) {
        last_scaled_step = it.step_scale * diag.cwiseSqrt().cwiseProduct(*step).norm();
      }
      problem->StepAccepted(it.cost_change / cost);
      problem->AcceptCandidate(slot);
      const auto t_lin = Clock::now();
      cost = problem->Linearize();
      it.linearize_time_s = Seconds(t_lin, Clock::now());
      ++summary.num_linearizations;
      if (lm && multiplicative) {
        if (lambda > 0) lambda /= o.lambda_decrease;
        if (lambda < o.lambda_restart) lambda = 0.0;
      } else if (lm && clamped) {
        lambda = std::max(o.min_lambda, lambda / o.lambda_decrease);
      } else if (lm) {
        const double r = 2 * it.gain_ratio - 1;
        lambda *= std::max(1.0 / 3.0, 1.0 - r * r * r);
        lambda = std::max(lambda, o.min_lambda);
        nu = 2;
      }
    } else {
      ++rejections_in_a_row;
      raise_lambda();
    }
    if ((model_converged || step_converged) && stationary) {
      summary.converged = true;
      summary.termination = step_converged ? "step max-norm tolerance reached"
                                           : "model decrease tolerance reached";
      finish(true);
      break;
    }
    if (function_converged) {
      if (stationary) {
        summary.converged = true;
        summary.termination = "function tolerance reached";
        finish(true);
        break;
      }
      vetoed = true;
    }
    if (count_accepted && rejections_in_a_row >= o.max_consecutive_rejections) {
      const bool tiny = dx.allFinite() && dx.cwiseAbs().maxCoeff() < o.rejected_step_tolerance;
      summary.converged = tiny && stationary;
      summary.termination = tiny ? "rejected step below rejected_step_tolerance (at the minimum)"
                                 : "no descent step found";
      finish(true);
      break;
    }
    // The frontend's `|inc| < eps: break` after the damping update; the old loops checked
    // the lambda cap first on a rejected step.
    if (o.step_norm_tolerance > 0 && problem->StepNorm(dx) < o.step_norm_tolerance &&
        !(lm && lambda > o.max_lambda)) {
      summary.converged = stationary;
      summary.termination = "step norm tolerance reached";
      finish(true);
      break;
    }
    if (finish(lm && lambda > o.max_lambda)) {
      summary.termination = vetoed ? "no progress: lambda exceeded max_lambda at a non-stationary "
                                     "point (step / cost tolerance reached, gradient not small)"
                                   : "lambda exceeded max_lambda";
      break;
    }
  }
  summary.final_cost = cost;
  summary.total_time_s = Seconds(t_start, Clock::now());
}

}  // namespace dvio
