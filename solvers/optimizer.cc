// Gauss-Newton / Levenberg-Marquardt (optimizer.h).
#include "dvio/solvers/optimizer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "dvio/config/options_yaml.h"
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

// The factor graph as a trust-region problem: block-sparse linearization, the sparse
// Cholesky of the damped system with lagged factorization (PCG preconditioned by the last
// factor, OptimizerOptions), retraction through BlockSparseSystem.
class GraphProblem final : public TrustRegionProblem {
 public:
  GraphProblem(const FactorGraph& graph, const OptimizerOptions& options,
               const std::set<Key>& constant_keys, Values* values)
      : graph_(graph), options_(options), values_(values), system_(graph, *values, constant_keys),
        solver_(MakeLinearSolver(options.linear_solver)) {
    if (solver_->Analyze(system_.pattern()) != LinearSolverStatus::kOk) {
      throw std::runtime_error("linear solver analysis failed: " + solver_->message());
    }
    const int n = system_.dim();
    candidates_[0] = *values;
    if (options.step_extension) candidates_[1] = *values;
    r_.resize(n);
    z_.resize(n);
    p_.resize(n);
    ap_.resize(n);
    damped_.reserve(system_.hessian_values().size());
    forcing_ = std::max(options.pcg_relative_tolerance, options.pcg_forcing_max);
    pcg_cap_ = static_cast<int>(std::min<double>(
        options.pcg_max_iterations,
        options.pcg_cost_fraction * solver_->SolvesPerFactorization()));
    reuse_ = options.reuse_factorization && pcg_cap_ >= 2;
  }

  int NumParameters() const override { return system_.dim(); }
  double Linearize() override { return system_.Linearize(*values_); }
  const Eigen::VectorXd& Rhs() const override { return system_.rhs(); }
  void HessianDiagonal(Eigen::VectorXd* d) const override {
    const std::vector<int>& pos = system_.diagonal_positions();
    const std::vector<double>& h = system_.hessian_values();
    d->resize(system_.dim());
    for (int k = 0; k < system_.dim(); ++k) (*d)(k) = h[pos[k]];
  }

  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs,
                   Eigen::VectorXd* dx, double* residual_dot, IterationSummary* it) override {
    damped_.assign(system_.hessian_values().begin(), system_.hessian_values().end());
    if (damping) {
      const std::vector<int>& pos = system_.diagonal_positions();
      for (int k = 0; k < system_.dim(); ++k) damped_[pos[k]] += (*damping)(k);
    }
    dx->resize(system_.dim());
    *residual_dot = 0;
    if (reuse_ && have_factor_ && Pcg(rhs, dx, &it->pcg_iterations) && dx->allFinite()) {
      *residual_dot = dx->dot(r_);
      return true;
    }
    if (reuse_ && have_factor_) it->pcg_wasted_iterations = it->pcg_iterations;
    it->pcg_iterations = 0;
    const auto t_fact = Clock::now();
    LinearSolverStatus status = solver_->Factorize(damped_.data());
    it->factorize_time_s = Seconds(t_fact, Clock::now());
    it->factorized = true;
    have_factor_ = status == LinearSolverStatus::kOk;
    if (status == LinearSolverStatus::kOk) status = solver_->Solve(rhs.data(), dx->data());
    return status == LinearSolverStatus::kOk;
  }
  std::string LinearSolverMessage() const override { return solver_->message(); }

  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    system_.Retract(*values_, step, &candidates_[slot]);
    return system_.Cost(candidates_[slot]);
  }
  // The slot then holds the previous point: every free key is overwritten by the next
  // Retract, constant and foreign keys are equal in both, so no copy is needed.
  void AcceptCandidate(int slot) override { std::swap(*values_, candidates_[slot]); }
  double StateNorm() const override {
    double x_norm2 = 0;
    for (Key key : system_.keys()) x_norm2 += AmbientSquaredNorm(values_->variable(key));
    return std::sqrt(x_norm2);
  }
  // Only when every free variable is a plain vector (Vector3 / VectorN: its coordinates are
  // its tangent coordinates).
  bool ParameterMagnitudes(Eigen::VectorXd* m) const override {
    m->resize(system_.dim());
    for (int var = 0; var < system_.num_variables(); ++var) {
      const Variable& x = values_->variable(system_.keys()[var]);
      const Eigen::VectorXd* v = std::get_if<Eigen::VectorXd>(&x);
      const Eigen::Vector3d* v3 = std::get_if<Eigen::Vector3d>(&x);
      if (v) {
        m->segment(system_.offset(var), v->size()) = v->cwiseAbs();
      } else if (v3) {
        m->segment(system_.offset(var), 3) = v3->cwiseAbs();
      } else {
        return false;
      }
    }
    return true;
  }
  void StepAccepted(double relative_cost_decrease) override {
    forcing_ = std::clamp(relative_cost_decrease, options_.pcg_relative_tolerance,
                          std::max(options_.pcg_relative_tolerance, options_.pcg_forcing_max));
  }

  // r_vv by the forward difference of Transtrum & Sethna, (2/h) ((r(x + h v) - r(x)) / h - J v),
  // of each factor's whitened residual (h = acceleration_difference_step; one-sided, so a
  // step at the edge of a model's domain is not sampled beyond it), the IRLS weight
  // sqrt(rho') at x applied like to the Jacobian; rhs = -sum_f J_f^T r_vv,f. False when
  // |r_vv| h^2 / 2 is within 1e3 x its rounding (4 eps |r|).
  bool SecondDirectionalRhs(const Eigen::VectorXd& v, Eigen::VectorXd* rhs) override {
    const double h = options_.acceleration_difference_step;
    plus_ = *values_;
    system_.Retract(*values_, h * v, &plus_);
    rhs->setZero(system_.dim());
    std::vector<Eigen::MatrixXd> jac;
    std::vector<double*> jac_ptr;
    Eigen::VectorXd e_w, jv;
    double r_vv_norm2 = 0, e_norm2 = 0;
    for (const auto& factor : graph_) {
      const int m = factor->residual_dim();
      const size_t num_keys = factor->keys().size();
      jac.resize(num_keys);
      jac_ptr.assign(num_keys, nullptr);
      bool any_free = false;
      for (size_t i = 0; i < num_keys; ++i) {
        if (system_.IndexOf(factor->keys()[i]) < 0) continue;
        jac[i].resize(m, factor->variable_dim(i));
        jac_ptr[i] = jac[i].data();
        any_free = true;
      }
      if (!any_free) continue;
      e_w.resize(m);
      factor->Linearize(*values_, e_w.data(), jac_ptr.data());
      const Eigen::VectorXd e0 = factor->WhitenedResidual(*values_);
      const double e0_norm = e0.norm();
      const double weight = e0_norm > 0 ? e_w.norm() / e0_norm : 1.0;
      if (!(weight > 0)) continue;  // no information from this factor at x
      jv.setZero(m);
      for (size_t i = 0; i < num_keys; ++i) {
        if (!jac_ptr[i]) continue;
        const int var = system_.IndexOf(factor->keys()[i]);
        jv += jac[i] * v.segment(system_.offset(var), system_.var_dim(var));
      }
      const Eigen::VectorXd r_vv =
          (2.0 / h) * ((factor->WhitenedResidual(plus_) - e0) / h - jv / weight);
      r_vv_norm2 += r_vv.squaredNorm();
      e_norm2 += e0_norm * e0_norm;
      for (size_t i = 0; i < num_keys; ++i) {
        if (!jac_ptr[i]) continue;
        const int var = system_.IndexOf(factor->keys()[i]);
        rhs->segment(system_.offset(var), system_.var_dim(var)) -=
            weight * jac[i].transpose() * r_vv;
      }
    }
    constexpr double kEps = std::numeric_limits<double>::epsilon();
    if (std::isfinite(r_vv_norm2) &&
        std::sqrt(r_vv_norm2) * h * h / 2 <= 4e3 * kEps * std::sqrt(e_norm2)) {
      return false;
    }
    return true;  // a non-finite rhs rejects the step
  }

 private:
  // PCG on the damped system, preconditioned by the last factorization. True if converged
  // (|b - A dx| <= forcing |b|; r_ holds b - A dx). Abandoned as soon as the observed mean
  // residual reduction per iteration predicts more than pcg_cap_ iterations, so a stale
  // factor costs a few iterations, not pcg_cap_.
  bool Pcg(const Eigen::VectorXd& b, Eigen::VectorXd* dx, int* iterations) {
    const double tol = forcing_ * b.norm();
    *iterations = 0;
    if (solver_->Solve(b.data(), dx->data()) != LinearSolverStatus::kOk) return false;
    system_.MultiplySymmetric(damped_.data(), dx->data(), ap_.data());
    r_ = b - ap_;
    const double r0 = r_.norm();
    if (r0 <= tol) return true;
    if (solver_->Solve(r_.data(), z_.data()) != LinearSolverStatus::kOk) return false;
    p_ = z_;
    double rz = r_.dot(z_);
    for (int k = 1; k <= pcg_cap_; ++k) {
      system_.MultiplySymmetric(damped_.data(), p_.data(), ap_.data());
      const double pap = p_.dot(ap_);
      if (!(pap > 0)) return false;
      const double alpha = rz / pap;
      *dx += alpha * p_;
      r_ -= alpha * ap_;
      *iterations = k;
      const double rk = r_.norm();
      if (rk <= tol) return true;
      if (k >= 2) {
        const double rate = std::pow(rk / r0, 1.0 / k);
        if (!(rate < 1.0) || k + std::log(tol / rk) / std::log(rate) > pcg_cap_) return false;
      }
      if (solver_->Solve(r_.data(), z_.data()) != LinearSolverStatus::kOk) return false;
      const double rz_new = r_.dot(z_);
      p_ = z_ + (rz_new / rz) * p_;
      rz = rz_new;
    }
    return false;
  }

  const FactorGraph& graph_;
  const OptimizerOptions& options_;
  Values* values_;
  BlockSparseSystem system_;
  std::unique_ptr<LinearSolver> solver_;
  Values candidates_[2];
  Values plus_;  // x + h v of SecondDirectionalRhs
  Eigen::VectorXd r_, z_, p_, ap_;
  std::vector<double> damped_;
  bool have_factor_ = false;
  // Inexact-Newton forcing term of the PCG path: the relative cost decrease of the last
  // accepted step, clamped to [pcg_relative_tolerance, pcg_forcing_max].
  double forcing_ = 0;
  int pcg_cap_ = 0;
  bool reuse_ = false;
};

}  // namespace

void ValidateOptions(const OptimizerOptions& o) { ValidateTrustRegionOptions(o); }

OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path) {
  return LoadOptionsFile<OptimizerOptions>(yaml_path);
}

OptimizerOptions LoadOptimizerOptions(const std::string& yaml_path, OptimizerOptions base) {
  return LoadOptionsFile(yaml_path, std::move(base));
}

OptimizerOptions LoadOptimizerOptions(std::istream& in, const std::string& name, OptimizerOptions base) {
  return LoadOptions(in, name, std::move(base));
}

std::string OptimizerOptionsYaml(const OptimizerOptions& o) { return OptionsToYaml(o); }

void SaveOptimizerOptions(const OptimizerOptions& o, const std::string& yaml_path) {
  std::ofstream out(yaml_path);
  if (!out) throw std::runtime_error(yaml_path + ": cannot open for writing");
  out << OptimizerOptionsYaml(o);
}

Optimizer::Optimizer(const FactorGraph& graph, OptimizerOptions options,
                     std::set<Key> constant_keys)
    : graph_(graph), options_(std::move(options)), constant_keys_(std::move(constant_keys)) {}

OptimizerSummary Optimizer::Optimize(Values* values) {
  const auto t_start = Clock::now();
  GraphProblem problem(graph_, options_, constant_keys_, values);
  OptimizerSummary summary = TrustRegionMinimizer(options_).Minimize(&problem);
  // Include the system's construction and analysis, as before the core existed.
  summary.total_time_s = Seconds(t_start, Clock::now());
  return summary;
}

}  // namespace dvio
