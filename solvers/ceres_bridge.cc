// Ceres bridge (ceres_bridge.h).
#include "dvio/solvers/ceres_bridge.h"

#include <Eigen/Geometry>
#include <stdexcept>

namespace dvio {
namespace {

constexpr int RowMajor = Eigen::RowMajor;

// Q(q) (4 x 3): d(q (x) [d/2; 1])/dd = 0.5 Q(q), rows (x, y, z, w).
Eigen::Matrix<double, 4, 3> QuaternionQ(const double* q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  Eigen::Matrix<double, 4, 3> m;
  m << w, -z, y,
       z, w, -x,
       -y, x, w,
       -x, -y, -z;
  return m;
}

SE3 SE3FromAmbient(const double* x) {
  return SE3(Eigen::Quaterniond(x[3], x[0], x[1], x[2]), Eigen::Vector3d(x[4], x[5], x[6]));
}
void SE3ToAmbient(const SE3& T, double* x) {
  const Eigen::Quaterniond& q = T.rotation().quaternion();
  x[0] = q.x(); x[1] = q.y(); x[2] = q.z(); x[3] = q.w();
  x[4] = T.translation().x(); x[5] = T.translation().y(); x[6] = T.translation().z();
}

// A dvio robust kernel as a Ceres loss (same rho).
class KernelLoss final : public ceres::LossFunction {
 public:
  explicit KernelLoss(const RobustKernel* kernel) : kernel_(kernel) {}
  void Evaluate(double s, double rho[3]) const override {
    const RobustValue v = kernel_->Evaluate(s);
    rho[0] = v.rho;
    rho[1] = v.drho;
    rho[2] = v.d2rho;
  }

 private:
  const RobustKernel* kernel_;
};

}  // namespace

bool SE3Manifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  SE3ToAmbient(SE3FromAmbient(x).Retract(Eigen::Map<const SE3::Tangent>(delta)), x_plus_delta);
  return true;
}

bool SE3Manifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, RowMajor>> J(jacobian);
  J.setZero();
  J.block<4, 3>(0, 0) = 0.5 * QuaternionQ(x);
  J.block<3, 3>(4, 3) = Eigen::Quaterniond(x[3], x[0], x[1], x[2]).normalized().toRotationMatrix();
  return true;
}

bool SE3Manifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<SE3::Tangent> out(y_minus_x);
  out = SE3FromAmbient(x).Local(SE3FromAmbient(y));
  return true;
}

bool SE3Manifold::MinusJacobian(const double* x, double* jacobian) const {
  PlusJacobianPseudoInverse(x, jacobian);
  return true;
}

void SE3Manifold::PlusJacobianPseudoInverse(const double* x, double* jacobian) {
  Eigen::Map<Eigen::Matrix<double, 6, 7, RowMajor>> J(jacobian);
  J.setZero();
  J.block<3, 4>(0, 0) = 2.0 * QuaternionQ(x).transpose();
  J.block<3, 3>(3, 4) =
      Eigen::Quaterniond(x[3], x[0], x[1], x[2]).normalized().toRotationMatrix().transpose();
}

bool SE2Manifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const SE2 T = SE2(x[0], Eigen::Vector2d(x[1], x[2])).Retract(Eigen::Map<const Eigen::Vector3d>(delta));
  x_plus_delta[0] = T.theta();
  x_plus_delta[1] = T.translation().x();
  x_plus_delta[2] = T.translation().y();
  return true;
}

bool SE2Manifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 3, 3, RowMajor>> J(jacobian);
  const double c = std::cos(x[0]), s = std::sin(x[0]);
  J << 1, 0, 0, 0, c, -s, 0, s, c;
  return true;
}

bool SE2Manifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<Eigen::Vector3d> out(y_minus_x);
  out = SE2(x[0], Eigen::Vector2d(x[1], x[2])).Local(SE2(y[0], Eigen::Vector2d(y[1], y[2])));
  return true;
}

bool SE2Manifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 3, 3, RowMajor>> J(jacobian);
  const double c = std::cos(x[0]), s = std::sin(x[0]);
  J << 1, 0, 0, 0, c, s, 0, -s, c;
  return true;
}

std::vector<double> ToAmbient(const Variable& v) {
  return std::visit(
      [](const auto& x) -> std::vector<double> {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, SE3>) {
          std::vector<double> a(7);
          SE3ToAmbient(x, a.data());
          return a;
        } else if constexpr (std::is_same_v<T, SE2>) {
          return {x.theta(), x.translation().x(), x.translation().y()};
        } else if constexpr (std::is_same_v<T, ImuBias>) {
          const auto t = x.vector();
          return {t.data(), t.data() + 6};
        } else {
          return {x.data(), x.data() + x.size()};
        }
      },
      v);
}

Variable FromAmbient(const Variable& prototype, const double* a) {
  return std::visit(
      [a](const auto& x) -> Variable {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, SE3>) {
          return SE3FromAmbient(a);
        } else if constexpr (std::is_same_v<T, SE2>) {
          return SE2(a[0], Eigen::Vector2d(a[1], a[2]));
        } else if constexpr (std::is_same_v<T, ImuBias>) {
          return ImuBias::FromVector(Eigen::Map<const ImuBias::Tangent>(a));
        } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
          return Eigen::Vector3d(a[0], a[1], a[2]);
        } else {
          return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(a, x.size()));
        }
      },
      prototype);
}

FactorCostFunction::FactorCostFunction(std::shared_ptr<const Factor> factor, const Values& prototype)
    : factor_(std::move(factor)) {
  set_num_residuals(factor_->residual_dim());
  for (size_t k = 0; k < factor_->size(); ++k) {
    const Key key = factor_->keys()[k];
    const Variable& v = prototype.variable(key);
    types_.push_back(static_cast<int>(v.index()));
    mutable_parameter_block_sizes()->push_back(static_cast<int32_t>(ToAmbient(v).size()));
    if (!scratch_values_.contains(key)) scratch_values_.Insert(key, v);
    tangent_jacobians_.emplace_back(factor_->residual_dim() * factor_->variable_dim(k));
  }
  tangent_ptrs_.resize(factor_->size());
}

bool FactorCostFunction::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const size_t nk = factor_->size();
  for (size_t k = 0; k < nk; ++k) {
    const Key key = factor_->keys()[k];
    scratch_values_.Update(key, FromAmbient(scratch_values_.variable(key), parameters[k]));
  }
  const int m = factor_->residual_dim();
  bool any = false;
  for (size_t k = 0; k < nk; ++k) {
    tangent_ptrs_[k] = (jacobians && jacobians[k]) ? tangent_jacobians_[k].data() : nullptr;
    any = any || tangent_ptrs_[k] != nullptr;
  }
  factor_->EvaluateUnwhitened(scratch_values_, residuals, any ? tangent_ptrs_.data() : nullptr);
  const NoiseModel& noise = factor_->noise_model();
  noise.WhitenInPlace(residuals);
  if (!any) return true;
  for (size_t k = 0; k < nk; ++k) {
    if (!tangent_ptrs_[k]) continue;
    const int n = factor_->variable_dim(k);
    noise.WhitenJacobianInPlace(tangent_ptrs_[k], n);
    Eigen::Map<const Eigen::MatrixXd> jt(tangent_ptrs_[k], m, n);
    const int amb = parameter_block_sizes()[k];
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, RowMajor>> ja(jacobians[k], m, amb);
    if (types_[k] == 0) {  // SE3
      double pinv[42];
      SE3Manifold::PlusJacobianPseudoInverse(parameters[k], pinv);
      // Coefficient-based product: m x 6 times 6 x 7 is too small for Eigen's GEMM kernel.
      ja.noalias() = jt.lazyProduct(Eigen::Map<const Eigen::Matrix<double, 6, 7, RowMajor>>(pinv));
    } else if (types_[k] == 1) {  // SE2: P^+ = P^-1 = diag(1, R^T)
      const double c = std::cos(parameters[k][0]), s = std::sin(parameters[k][0]);
      Eigen::Matrix3d pinv;
      pinv << 1, 0, 0, 0, c, s, 0, -s, c;
      ja.noalias() = jt.lazyProduct(pinv);
    } else {
      ja = jt;
    }
  }
  return true;
}

CeresProblem::CeresProblem(const FactorGraph& graph, const Values& values,
                           const std::set<Key>& constant_keys) {
  graph.CheckValuesCover(values);
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
  for (Key key : graph.Keys()) {
    const Variable& v = values.variable(key);
    prototype_.Insert(key, v);
    std::vector<double>& block = storage_[key];
    block = ToAmbient(v);
    ceres::Manifold* manifold = nullptr;
    if (std::holds_alternative<SE3>(v)) manifold = new SE3Manifold;
    if (std::holds_alternative<SE2>(v)) manifold = new SE2Manifold;
    problem_->AddParameterBlock(block.data(), static_cast<int>(block.size()), manifold);
    if (constant_keys.count(key)) problem_->SetParameterBlockConstant(block.data());
  }
  for (const auto& factor : graph) {
    std::vector<double*> blocks;
    for (Key key : factor->keys()) blocks.push_back(storage_.at(key).data());
    ceres::LossFunction* loss =
        factor->robust_kernel() ? new KernelLoss(factor->robust_kernel()) : nullptr;
    problem_->AddResidualBlock(new FactorCostFunction(factor, values), loss, blocks);
  }
}

void CeresProblem::CopyTo(Values* values) const {
  for (const auto& [key, block] : storage_) {
    values->InsertOrAssign(key, FromAmbient(prototype_.variable(key), block.data()));
  }
}

ceres::Solver::Options CeresOptionsFrom(const OptimizerOptions& o) {
  ceres::Solver::Options c;
  c.minimizer_type = ceres::TRUST_REGION;
  c.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  c.linear_solver_type =
      o.linear_solver == "dense" ? ceres::DENSE_QR : ceres::SPARSE_NORMAL_CHOLESKY;
  c.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  c.max_num_iterations = o.max_iterations;
  c.function_tolerance = o.function_tolerance;
  c.gradient_tolerance = o.gradient_tolerance;
  c.parameter_tolerance = o.parameter_tolerance;
  c.initial_trust_region_radius = 1.0 / o.initial_lambda;
  c.max_trust_region_radius = 1.0 / o.min_lambda;
  c.min_trust_region_radius = 1.0 / o.max_lambda;
  c.min_relative_decrease = o.min_gain_ratio;
  c.min_lm_diagonal = o.min_diagonal;
  c.max_lm_diagonal = o.max_diagonal;
  c.num_threads = 1;
  c.logging_type = ceres::SILENT;
  c.minimizer_progress_to_stdout = false;
  return c;
}

OptimizerSummary SolveWithCeres(const FactorGraph& graph, const OptimizerOptions& options,
                                const std::set<Key>& constant_keys, Values* values,
                                ceres::Solver::Summary* ceres_summary) {
  CeresProblem problem(graph, *values, constant_keys);
  ceres::Solver::Summary summary;
  ceres::Solve(CeresOptionsFrom(options), &problem.problem(), &summary);
  problem.CopyTo(values);
  OptimizerSummary out;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.termination = summary.message;
  out.total_time_s = summary.total_time_in_seconds;
  out.num_linearizations = summary.num_jacobian_evaluations;
  for (const auto& it : summary.iterations) {
    IterationSummary s;
    s.iteration = it.iteration;
    s.cost = it.cost;
    s.cost_change = it.cost_change;
    s.gradient_max_norm = it.gradient_max_norm;
    s.step_norm = it.step_norm;
    s.lambda = 1.0 / it.trust_region_radius;
    s.gain_ratio = it.relative_decrease;
    s.step_accepted = it.step_is_successful;
    s.linear_solver_time_s = it.step_solver_time_in_seconds;
    s.iteration_time_s = it.iteration_time_in_seconds;
    s.cumulative_time_s = it.cumulative_time_in_seconds;
    out.iterations.push_back(s);
  }
  if (ceres_summary) *ceres_summary = summary;
  return out;
}

}  // namespace dvio
