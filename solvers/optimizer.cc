// Gauss-Newton / Levenberg-Marquardt (optimizer.h).
#include "dvio/solvers/optimizer.h"

#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "dvio/graph/block_sparse_system.h"

namespace dvio {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double AmbientSquaredNorm(const Variable& v) {
  return std::visit(
      [](const auto& x) -> double {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, SE3>) {
          return x.rotation().quaternion().coeffs().squaredNorm() + x.translation().squaredNorm();
        } else if constexpr (std::is_same_v<T, SE2>) {
          return x.theta() * x.theta() + x.translation().squaredNorm();
        } else if constexpr (std::is_same_v<T, ImuBias>) {
          return x.vector().squaredNorm();
        } else {
          return x.squaredNorm();
        }
      },
      v);
}

}  // namespace

OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(yaml_path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  OptimizerOptions o;
  if (!root || root.IsNull()) return o;
  if (!root.IsMap()) throw std::runtime_error(yaml_path + ": expected a YAML map of options");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    try {
      if (key == "algorithm") {
        const std::string a = v.as<std::string>();
        if (a == "lm") o.algorithm = OptimizerOptions::Algorithm::kLevenbergMarquardt;
        else if (a == "gn") o.algorithm = OptimizerOptions::Algorithm::kGaussNewton;
        else throw std::runtime_error("algorithm must be lm or gn, not '" + a + "'");
      } else if (key == "linear_solver") { o.linear_solver = v.as<std::string>();
      } else if (key == "max_iterations") { o.max_iterations = v.as<int>();
      } else if (key == "function_tolerance") { o.function_tolerance = v.as<double>();
      } else if (key == "gradient_tolerance") { o.gradient_tolerance = v.as<double>();
      } else if (key == "parameter_tolerance") { o.parameter_tolerance = v.as<double>();
      } else if (key == "initial_lambda") { o.initial_lambda = v.as<double>();
      } else if (key == "min_lambda") { o.min_lambda = v.as<double>();
      } else if (key == "max_lambda") { o.max_lambda = v.as<double>();
      } else if (key == "min_gain_ratio") { o.min_gain_ratio = v.as<double>();
      } else if (key == "min_diagonal") { o.min_diagonal = v.as<double>();
      } else if (key == "max_diagonal") { o.max_diagonal = v.as<double>();
      } else if (key == "verbose") { o.verbose = v.as<bool>();
      } else if (key == "step_extension") { o.step_extension = v.as<bool>();
      } else if (key == "max_step_extension") { o.max_step_extension = v.as<double>();
      } else if (key == "reuse_factorization") { o.reuse_factorization = v.as<bool>();
      } else if (key == "pcg_max_iterations") { o.pcg_max_iterations = v.as<int>();
      } else if (key == "pcg_forcing_max") { o.pcg_forcing_max = v.as<double>();
      } else if (key == "pcg_cost_fraction") { o.pcg_cost_fraction = v.as<double>();
      } else if (key == "pcg_relative_tolerance") { o.pcg_relative_tolerance = v.as<double>();
      } else {
        throw std::runtime_error("unknown option '" + key + "'");
      }
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(yaml_path + ":" + std::to_string(v.Mark().line + 1) + ": option '" +
                               key + "': " + e.msg);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(yaml_path + ":" + std::to_string(kv.first.Mark().line + 1) + ": " +
                               e.what());
    }
  }
  return o;
}

void SaveOptimizerOptions(const OptimizerOptions& o, const std::string& yaml_path) {
  std::ofstream out(yaml_path);
  if (!out) throw std::runtime_error(yaml_path + ": cannot open for writing");
  out.precision(17);
  out << "algorithm: "
      << (o.algorithm == OptimizerOptions::Algorithm::kGaussNewton ? "gn" : "lm") << "\n"
      << "linear_solver: " << o.linear_solver << "\n"
      << "max_iterations: " << o.max_iterations << "\n"
      << "function_tolerance: " << o.function_tolerance << "\n"
      << "gradient_tolerance: " << o.gradient_tolerance << "\n"
      << "parameter_tolerance: " << o.parameter_tolerance << "\n"
      << "initial_lambda: " << o.initial_lambda << "\n"
      << "min_lambda: " << o.min_lambda << "\n"
      << "max_lambda: " << o.max_lambda << "\n"
      << "min_gain_ratio: " << o.min_gain_ratio << "\n"
      << "min_diagonal: " << o.min_diagonal << "\n"
      << "max_diagonal: " << o.max_diagonal << "\n"
      << "verbose: " << (o.verbose ? "true" : "false") << "\n"
      << "step_extension: " << (o.step_extension ? "true" : "false") << "\n"
      << "max_step_extension: " << o.max_step_extension << "\n"
      << "reuse_factorization: " << (o.reuse_factorization ? "true" : "false") << "\n"
      << "pcg_max_iterations: " << o.pcg_max_iterations << "\n"
      << "pcg_cost_fraction: " << o.pcg_cost_fraction << "\n"
      << "pcg_forcing_max: " << o.pcg_forcing_max << "\n"
      << "pcg_relative_tolerance: " << o.pcg_relative_tolerance << "\n";
}

std::string OptimizerSummary::Header() {
  return "iter          cost     cost_change   |gradient|        |step|       lambda   "
         "gain_ratio  accepted  solve_s  fact_s  lin_s  pcg  waste  scale    iter_s   total_s";
}

std::string OptimizerSummary::Line(const IterationSummary& it) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%4d %13.6e %15.6e %12.4e %13.4e %12.4e %12.4e  %8s %8.4f %7.4f %6.4f %4d %6d %5.2f %9.4f "
                "%9.4f",
                it.iteration, it.cost, it.cost_change, it.gradient_max_norm, it.step_norm,
                it.lambda, it.gain_ratio, it.step_accepted ? "yes" : "no",
                it.linear_solver_time_s, it.factorize_time_s, it.linearize_time_s,
                it.pcg_iterations, it.pcg_wasted_iterations, it.step_scale, it.iteration_time_s,
                it.cumulative_time_s);
  return buf;
}

std::string OptimizerSummary::Report() const {
  std::ostringstream os;
  os << Header() << "\n";
  for (const auto& it : iterations) os << Line(it) << "\n";
  os.precision(10);
  os << "initial cost " << initial_cost << ", final cost " << final_cost << ", "
     << iterations.size() << " iterations, " << total_time_s << " s, " << termination;
  return os.str();
}

Optimizer::Optimizer(const FactorGraph& graph, OptimizerOptions options,
                     std::set<Key> constant_keys)
    : graph_(graph), options_(std::move(options)), constant_keys_(std::move(constant_keys)) {}

OptimizerSummary Optimizer::Optimize(Values* values) {
  const auto t_start = Clock::now();
  const bool lm = options_.algorithm == OptimizerOptions::Algorithm::kLevenbergMarquardt;
  OptimizerSummary summary;
  BlockSparseSystem system(graph_, *values, constant_keys_);
  std::unique_ptr<LinearSolver> solver = MakeLinearSolver(options_.linear_solver);
  if (solver->Analyze(system.pattern()) != LinearSolverStatus::kOk) {
    throw std::runtime_error("linear solver analysis failed: " + solver->message());
  }
  const int n = system.dim();
  Values candidate = *values;
  Values extended = options_.step_extension ? *values : Values();
  Eigen::VectorXd dx(n), diag(n), r(n), z(n), p(n), ap(n);
  bool have_factor = false;
  // Inexact-Newton forcing term of the PCG path: the relative cost decrease of the last
  // accepted step, clamped to [pcg_relative_tolerance, pcg_forcing_max].
  double forcing = std::max(options_.pcg_relative_tolerance, options_.pcg_forcing_max);
  const int pcg_cap = static_cast<int>(std::min<double>(
      options_.pcg_max_iterations, options_.pcg_cost_fraction * solver->SolvesPerFactorization()));
  const bool reuse = options_.reuse_factorization && pcg_cap >= 2;
  // PCG on the damped system, preconditioned by the last factorization. True if converged
  // (|b - A dx| <= pcg_relative_tolerance |b|; r holds b - A dx). Abandoned as soon as the
  // observed mean residual reduction per iteration predicts more than pcg_cap iterations,
  // so a stale factor costs a few iterations, not pcg_cap.
  auto pcg = [&](const std::vector<double>& a, int* iterations) {
    const Eigen::VectorXd& b = system.rhs();
    const double tol = forcing * b.norm();
    *iterations = 0;
    if (solver->Solve(b.data(), dx.data()) != LinearSolverStatus::kOk) return false;
    system.MultiplySymmetric(a.data(), dx.data(), ap.data());
    r = b - ap;
    const double r0 = r.norm();
    if (r0 <= tol) return true;
    if (solver->Solve(r.data(), z.data()) != LinearSolverStatus::kOk) return false;
    p = z;
    double rz = r.dot(z);
    for (int k = 1; k <= pcg_cap; ++k) {
      system.MultiplySymmetric(a.data(), p.data(), ap.data());
      const double pap = p.dot(ap);
      if (!(pap > 0)) return false;
      const double alpha = rz / pap;
      dx += alpha * p;
      r -= alpha * ap;
      *iterations = k;
      const double rk = r.norm();
      if (rk <= tol) return true;
      if (k >= 2) {
        const double rate = std::pow(rk / r0, 1.0 / k);
        if (!(rate < 1.0) || k + std::log(tol / rk) / std::log(rate) > pcg_cap) return false;
      }
      if (solver->Solve(r.data(), z.data()) != LinearSolverStatus::kOk) return false;
      const double rz_new = r.dot(z);
      p = z + (rz_new / rz) * p;
      rz = rz_new;
    }
    return false;
  };
  std::vector<double> damped;
  damped.reserve(system.hessian_values().size());
  const std::vector<int>& diag_pos = system.diagonal_positions();

  double cost = system.Linearize(*values);
  summary.num_linearizations = 1;
  summary.initial_cost = cost;
  double lambda = options_.initial_lambda;
  double nu = 2.0;
  auto t_prev = Clock::now();
  summary.termination = "max_iterations reached";
  for (int iter = 0; iter < options_.max_iterations; ++iter) {
    IterationSummary it;
    it.iteration = iter;
    it.cost = cost;
    it.lambda = lm ? lambda : 0.0;
    it.gradient_max_norm = n > 0 ? system.rhs().cwiseAbs().maxCoeff() : 0.0;
    auto finish = [&](bool stop) {
      const auto now = Clock::now();
      it.iteration_time_s = Seconds(t_prev, now);
      it.cumulative_time_s = Seconds(t_start, now);
      t_prev = now;
      summary.iterations.push_back(it);
      if (options_.verbose) std::cout << OptimizerSummary::Line(it) << std::endl;
      return stop;
    };
    if (it.gradient_max_norm <= options_.gradient_tolerance) {
      summary.converged = true;
      summary.termination = "gradient tolerance reached";
      finish(true);
      break;
    }
    // Damped system.
    damped.assign(system.hessian_values().begin(), system.hessian_values().end());
    if (lm) {
      for (int k = 0; k < n; ++k) {
        const double d = std::clamp(damped[diag_pos[k]], options_.min_diagonal,
                                    options_.max_diagonal);
        diag(k) = d;
        damped[diag_pos[k]] += lambda * d;
      }
    }
    const auto t_solve = Clock::now();
    LinearSolverStatus status = LinearSolverStatus::kFailed;
    bool inexact = false;
    if (reuse && have_factor && pcg(damped, &it.pcg_iterations) && dx.allFinite()) {
      status = LinearSolverStatus::kOk;
      inexact = true;
    } else {
      if (reuse && have_factor) it.pcg_wasted_iterations = it.pcg_iterations;
      it.pcg_iterations = 0;
      const auto t_fact = Clock::now();
      status = solver->Factorize(damped.data());
      it.factorize_time_s = Seconds(t_fact, Clock::now());
      it.factorized = true;
      ++summary.num_factorizations;
      have_factor = status == LinearSolverStatus::kOk;
      if (status == LinearSolverStatus::kOk) status = solver->Solve(system.rhs().data(), dx.data());
    }
    it.linear_solver_time_s = Seconds(t_solve, Clock::now());
    if (status != LinearSolverStatus::kOk || !dx.allFinite()) {
      if (!lm) {
        summary.termination = std::string("linear solver: ") + solver->message();
        finish(true);
        break;
      }
      lambda *= nu;
      nu *= 2;
      if (finish(lambda > options_.max_lambda)) {
        summary.termination = "lambda exceeded max_lambda (linear solver failing)";
        break;
      }
      continue;
    }
    it.step_norm = dx.norm();
    double x_norm2 = 0;
    for (Key key : system.keys()) x_norm2 += AmbientSquaredNorm(values->variable(key));
    const double x_norm = std::sqrt(x_norm2);
    if (it.step_norm <= options_.parameter_tolerance * (x_norm + options_.parameter_tolerance)) {
      summary.converged = true;
      summary.termination = "parameter tolerance reached";
      finish(true);
      break;
    }
    system.Retract(*values, dx, &candidate);
    const auto t_cost = Clock::now();
    const double new_cost = system.Cost(candidate);
    it.cost_time_s = Seconds(t_cost, Clock::now());
    it.cost_change = cost - new_cost;
    // Model decrease: b^T dx - 0.5 dx^T H dx = 0.5 (b^T dx + dx^T r + lambda dx^T D dx) with
    // r = b - (H + lambda D) dx (zero for a direct solve, the PCG residual otherwise).
    double model = system.rhs().dot(dx);
    if (inexact) model += dx.dot(r);
    if (lm) model += lambda * dx.dot(diag.cwiseProduct(dx));
    model *= 0.5;
    it.gain_ratio = model > 0 ? it.cost_change / model : 0.0;
    const bool function_converged =
        std::isfinite(new_cost) &&
        std::abs(it.cost_change) <= options_.function_tolerance * cost;
    const bool accept = !lm || (std::isfinite(new_cost) && it.gain_ratio > options_.min_gain_ratio);
    it.step_accepted = accept;
    if (accept && options_.step_extension && lm) {
      const double slope = -system.rhs().dot(dx);  // f'(0) along dx
      const double curvature = new_cost - cost - slope;
      if (slope < 0 && curvature > 0) {
        const double alpha = std::min(-slope / (2 * curvature), options_.max_step_extension);
        if (alpha > 1.2) {
          system.Retract(*values, alpha * dx, &extended);
          const double extended_cost = system.Cost(extended);
          if (std::isfinite(extended_cost) && extended_cost < new_cost) {
            std::swap(candidate, extended);
            it.step_scale = alpha;
            it.cost_change = cost - extended_cost;
            it.step_norm *= alpha;
          }
        }
      }
    }
    if (accept) {
      forcing = std::clamp(it.cost_change / cost, options_.pcg_relative_tolerance,
                           std::max(options_.pcg_relative_tolerance, options_.pcg_forcing_max));
      std::swap(*values, candidate);
      const auto t_lin = Clock::now();
      cost = system.Linearize(*values);
      it.linearize_time_s = Seconds(t_lin, Clock::now());
      ++summary.num_linearizations;
      if (lm) {
        const double r = 2 * it.gain_ratio - 1;
        lambda *= std::max(1.0 / 3.0, 1.0 - r * r * r);
        lambda = std::max(lambda, options_.min_lambda);
        nu = 2;
      }
      // candidate now holds the previous point: every free key is overwritten by the next
      // Retract, constant and foreign keys are equal in both, so no copy is needed.
    } else {
      lambda *= nu;
      nu *= 2;
    }
    if (function_converged) {
      summary.converged = true;
      summary.termination = "function tolerance reached";
      finish(true);
      break;
    }
    if (finish(lm && lambda > options_.max_lambda)) {
      summary.termination = "lambda exceeded max_lambda";
      break;
    }
  }
  summary.final_cost = cost;
  summary.total_time_s = Seconds(t_start, Clock::now());
  return summary;
}

}  // namespace dvio
