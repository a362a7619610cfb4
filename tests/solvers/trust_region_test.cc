// The trust-region core (solvers/trust_region.h) on its own, through a small dense problem
// written here: known solutions, Gauss-Newton vs Levenberg-Marquardt, each stopping rule,
// the stationarity veto, geodesic acceleration and the YAML options.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Cholesky>
#include <filesystem>
#include <fstream>
#include <functional>
#include <vector>

#include "dvio/solvers/trust_region.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

// Residual r(x), Jacobian J(x) and (optionally) r_vv(x, v), dense LDLT solves.
class DenseProblem : public TrustRegionProblem {
 public:
  using Residual = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;
  using Jacobian = std::function<Eigen::MatrixXd(const Eigen::VectorXd&)>;
  using SecondDerivative =
      std::function<Eigen::VectorXd(const Eigen::VectorXd&, const Eigen::VectorXd&)>;
  DenseProblem(Eigen::VectorXd x, Residual r, Jacobian j, SecondDerivative rvv = nullptr)
      : x_(std::move(x)), r_(std::move(r)), j_(std::move(j)), rvv_(std::move(rvv)) {}

  int NumParameters() const override { return static_cast<int>(x_.size()); }
  double Linearize() override {
    const Eigen::VectorXd r = r_(x_);
    J_ = j_(x_);
    H_ = J_.transpose() * J_;
    b_ = -J_.transpose() * r;
    ++linearizations;
    return 0.5 * r.squaredNorm();
  }
  const Eigen::VectorXd& Rhs() const override { return b_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override { *d = H_.diagonal(); }
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs,
                   Eigen::VectorXd* dx, double* residual_dot, IterationSummary* it) override {
    Eigen::MatrixXd a = H_;
    if (damping) a.diagonal() += *damping;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(a);
    it->factorized = true;
    *residual_dot = 0;
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
    *dx = ldlt.solve(rhs);
    return true;
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    candidate_[slot] = x_ + step;
    return 0.5 * r_(candidate_[slot]).squaredNorm();
  }
  void AcceptCandidate(int slot) override {
    history.push_back(x_);
    x_ = candidate_[slot];
  }
  double StateNorm() const override { return x_.norm(); }
  bool ParameterMagnitudes(Eigen::VectorXd* m) const override {
    *m = x_.cwiseAbs();
    return true;
  }
  bool SecondDirectionalRhs(const Eigen::VectorXd& v, Eigen::VectorXd* rhs) override {
    if (!rvv_) return false;
    *rhs = -J_.transpose() * rvv_(x_, v);
    return true;
  }

  const Eigen::VectorXd& x() const { return x_; }
  int linearizations = 0;
  std::vector<Eigen::VectorXd> history;  // the state before each accepted step

 private:
  Eigen::VectorXd x_;
  Residual r_;
  Jacobian j_;
  SecondDerivative rvv_;
  Eigen::MatrixXd J_, H_;
  Eigen::VectorXd b_;
  Eigen::VectorXd candidate_[2];
};

// Rosenbrock as least squares: r = [10 (x2 - x1^2), 1 - x1], minimum 0 at (1, 1).
DenseProblem Rosenbrock(double x1, double x2) {
  return DenseProblem(
      Eigen::Vector2d(x1, x2),
      [](const Eigen::VectorXd& x) {
        return Eigen::Vector2d(10 * (x(1) - x(0) * x(0)), 1 - x(0)).eval();
      },
      [](const Eigen::VectorXd& x) {
        Eigen::Matrix2d j;
        j << -20 * x(0), 10, -1, 0;
        return Eigen::MatrixXd(j);
      },
      [](const Eigen::VectorXd&, const Eigen::VectorXd& v) {
        return Eigen::Vector2d(-20 * v(0) * v(0), 0).eval();
      });
}

// A linear problem A x = y (3 residuals, 2 unknowns, non-zero residual at the solution).
DenseProblem Linear() {
  Eigen::Matrix<double, 3, 2> a;
  a << 1, 2, 3, -1, 0.5, 4;
  const Eigen::Vector3d y(1, 2, 3);
  return DenseProblem(
      Eigen::Vector2d(10, -7), [a, y](const Eigen::VectorXd& x) { return (a * x - y).eval(); },
      [a](const Eigen::VectorXd&) { return Eigen::MatrixXd(a); });
}

Eigen::Vector2d LinearSolution() {
  Eigen::Matrix<double, 3, 2> a;
  a << 1, 2, 3, -1, 0.5, 4;
  return (a.transpose() * a).ldlt().solve(a.transpose() * Eigen::Vector3d(1, 2, 3));
}

TrustRegionOptions Tight() {
  TrustRegionOptions o;
  o.function_tolerance = 1e-14;
  o.parameter_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  return o;
}

TEST(TrustRegion, LevenbergMarquardtSolvesRosenbrock) {
  DenseProblem p = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary s = TrustRegionMinimizer(Tight()).Minimize(&p);
  EXPECT_TRUE(s.converged) << s.Report();
  EXPECT_NEAR(p.x()(0), 1.0, 1e-8);
  EXPECT_NEAR(p.x()(1), 1.0, 1e-8);
  EXPECT_LT(s.final_cost, 1e-20);
  EXPECT_NEAR(s.initial_cost, 12.1, 1e-12);  // r = (-4.4, 2.2)
  EXPECT_EQ(s.num_linearizations, p.linearizations);
}

TEST(TrustRegion, GaussNewtonSolvesALinearProblemInOneStepLevenbergMarquardtInMore) {
  TrustRegionOptions o = Tight();
  o.algorithm = TrustRegionOptions::Algorithm::kGaussNewton;
  DenseProblem gn = Linear();
  const TrustRegionSummary sg = TrustRegionMinimizer(o).Minimize(&gn);
  EXPECT_TRUE(sg.converged) << sg.Report();
  EXPECT_LE((gn.x() - LinearSolution()).norm(), 1e-12);
  // The first step lands on the solution: the next iteration's gradient is at rounding.
  ASSERT_GE(sg.iterations.size(), 2u);
  EXPECT_LT(sg.iterations[1].gradient_max_norm, 1e-10);
  EXPECT_EQ(sg.iterations[0].lambda, 0.0);

  o.algorithm = TrustRegionOptions::Algorithm::kLevenbergMarquardt;
  o.initial_lambda = 1.0;  // damped: the first step falls short
  o.step_extension = false;
  DenseProblem lm = Linear();
  const TrustRegionSummary sl = TrustRegionMinimizer(o).Minimize(&lm);
  EXPECT_TRUE(sl.converged) << sl.Report();
  EXPECT_LE((lm.x() - LinearSolution()).norm(), 1e-9);
  EXPECT_GT(sl.iterations.size(), sg.iterations.size());
  EXPECT_GT(sl.iterations[1].gradient_max_norm, 1e-3);
}

TEST(TrustRegion, StopsOnTheGradient) {
  DenseProblem p = Linear();
  TrustRegionMinimizer(Tight()).Minimize(&p);  // now at the solution
  TrustRegionOptions o = Tight();
  o.gradient_tolerance = 1e-9;
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.termination, "gradient tolerance reached");
  ASSERT_EQ(s.iterations.size(), 1u);
  EXPECT_LE(s.iterations[0].gradient_max_norm, 1e-9);
}

TEST(TrustRegion, StopsOnTheCost) {
  TrustRegionOptions o = Tight();
  o.function_tolerance = 1e-3;
  o.initial_lambda = 1.0;  // damped steps: the cost approaches its (non-zero) minimum gradually
  o.step_extension = false;
  o.stationarity_tolerance = 0;  // the cost rule alone (the veto: the tests below)
  DenseProblem p = Linear();
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.termination, "function tolerance reached");
  const IterationSummary& last = s.iterations.back();
  EXPECT_LE(std::abs(last.cost_change), 1e-3 * last.cost);
  // The earlier iterations decreased the cost by more (else it would have stopped there).
  for (size_t k = 0; k + 1 < s.iterations.size(); ++k) {
    const IterationSummary& it = s.iterations[k];
    if (std::isfinite(it.cost_change)) {
      EXPECT_GT(std::abs(it.cost_change), 1e-3 * it.cost) << k;
    }
  }
}

TEST(TrustRegion, StopsOnTheStep) {
  TrustRegionOptions o = Tight();
  o.parameter_tolerance = 1e-3;
  o.function_tolerance = 0;
  DenseProblem p = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.termination, "parameter tolerance reached");
  const IterationSummary& last = s.iterations.back();
  EXPECT_LE(last.step_norm, 1e-3 * (p.x().norm() + 1e-3));
  EXPECT_FALSE(last.step_accepted);  // stopped before trying it
  EXPECT_GT(s.iterations.front().step_norm, 1e-3 * (p.x().norm() + 1e-3));
}

TEST(TrustRegion, StopsAfterMaxIterationsNotConverged) {
  TrustRegionOptions o = Tight();
  o.max_iterations = 3;
  DenseProblem p = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_FALSE(s.converged);
  EXPECT_EQ(s.termination, "max_iterations reached");
  EXPECT_EQ(s.iterations.size(), 3u);
  EXPECT_GT(s.final_cost, 1e-6);
}

// r(x) = exp(-x) + 1 (one residual, one parameter): the cost falls towards 0.5 forever as
// x grows, the gradient is tiny at x = 30, a Gauss-Newton step changes the cost by 1e-13.
// The cost test fires there. Without the stationarity check that is "converged"; with it,
// the point is recognized as non-stationary (the residual is parallel to J: cosine 1) and
// the run ends with "no progress", not converged.
DenseProblem Plateau() {
  return DenseProblem(
      Eigen::VectorXd::Constant(1, 30.0),
      [](const Eigen::VectorXd& x) { return Eigen::VectorXd::Constant(1, std::exp(-x(0)) + 1); },
      [](const Eigen::VectorXd& x) { return Eigen::MatrixXd::Constant(1, 1, -std::exp(-x(0))); });
}

TEST(TrustRegion, ANonStationaryCostOrStepStopIsNotConverged) {
  TrustRegionOptions o;
  o.gradient_tolerance = 1e-20;
  o.max_lambda = 1e32;
  o.stationarity_tolerance = 0;  // the check off: the old verdict
  DenseProblem off = Plateau();
  const TrustRegionSummary s_off = TrustRegionMinimizer(o).Minimize(&off);
  EXPECT_TRUE(s_off.converged) << s_off.Report();
  EXPECT_TRUE(s_off.termination == "function tolerance reached" ||
              s_off.termination == "parameter tolerance reached")
      << s_off.termination;

  o.stationarity_tolerance = 1e-6;
  DenseProblem on = Plateau();
  const TrustRegionSummary s_on = TrustRegionMinimizer(o).Minimize(&on);
  EXPECT_FALSE(s_on.converged) << s_on.Report();
  EXPECT_EQ(s_on.termination.rfind("no progress", 0), 0u) << s_on.termination;
  EXPECT_NEAR(s_on.iterations.back().stationarity, 1.0, 1e-9);
}

TEST(TrustRegion, StationarityAtARealMinimumIsSmall) {
  TrustRegionOptions o = Tight();
  o.stationarity_tolerance = 1e-6;
  DenseProblem p = Linear();  // non-zero residual at the solution
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_TRUE(s.converged) << s.Report();
  EXPECT_LE((p.x() - LinearSolution()).norm(), 1e-10);
  EXPECT_LE(s.iterations.back().stationarity, 1e-6);
}

TEST(TrustRegion, GeodesicAccelerationOnRosenbrock) {
  TrustRegionOptions o = Tight();
  o.step_extension = false;
  DenseProblem plain = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary sp = TrustRegionMinimizer(o).Minimize(&plain);
  o.geodesic_acceleration = true;
  DenseProblem accel = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary sa = TrustRegionMinimizer(o).Minimize(&accel);
  EXPECT_TRUE(sa.converged) << sa.Report();
  EXPECT_NEAR(accel.x()(0), 1.0, 1e-8);
  EXPECT_NEAR(accel.x()(1), 1.0, 1e-8);
  int accelerated = 0;
  for (const IterationSummary& it : sa.iterations) accelerated += it.accelerated;
  EXPECT_GT(accelerated, 0);
  for (const IterationSummary& it : sp.iterations) EXPECT_FALSE(it.accelerated);
  // Following the curved valley takes fewer iterations (measured: see the report).
  EXPECT_LT(sa.iterations.size(), sp.iterations.size()) << sp.Report() << "\n" << sa.Report();
}

TEST(TrustRegion, RelativeStepBoundHolds) {
  TrustRegionOptions o = Tight();
  o.max_relative_step = 0.25;
  o.relative_step_floor = 0.1;
  o.step_extension = false;
  DenseProblem p = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  EXPECT_TRUE(s.converged) << s.Report();
  EXPECT_NEAR(p.x()(0), 1.0, 1e-8);
  // Every accepted step moved each coordinate by at most 0.25 max(|x_i|, 0.1).
  ASSERT_GE(p.history.size(), 2u);
  double largest_ratio = 0;
  for (size_t k = 0; k < p.history.size(); ++k) {
    const Eigen::VectorXd& from = p.history[k];
    const Eigen::VectorXd& to = k + 1 < p.history.size() ? p.history[k + 1] : p.x();
    for (int i = 0; i < 2; ++i) {
      largest_ratio = std::max(largest_ratio,
                               std::abs(to(i) - from(i)) / (0.25 * std::max(std::abs(from(i)), 0.1)));
    }
  }
  EXPECT_LE(largest_ratio, 1.0 + 1e-12);
  EXPECT_GT(largest_ratio, 0.5);  // the bound was active, not vacuous
  // Unbounded, the first accepted step is longer than the bound allows.
  o.max_relative_step = 0;
  DenseProblem u = Rosenbrock(-1.2, 1.0);
  TrustRegionMinimizer(o).Minimize(&u);
  ASSERT_GE(u.history.size(), 2u);
  EXPECT_GT(std::abs(u.history[1](1) - u.history[0](1)), 0.25 * 1.0);
}

TEST(TrustRegion, OptionsFromYamlNameFileLineAndKey) {
  const testing::TempDir dir;
  const std::string path = dir.Path("trust_region.yaml");
  TrustRegionOptions o;
  o.scaling = TrustRegionOptions::Scaling::kMore;
  o.max_relative_step = 0.5;
  o.geodesic_acceleration = true;
  o.stationarity_tolerance = 1e-7;
  { std::ofstream(path) << TrustRegionOptionsYaml(o); }
  const TrustRegionOptions r = LoadTrustRegionOptions(path);
  EXPECT_EQ(r.scaling, TrustRegionOptions::Scaling::kMore);
  EXPECT_EQ(r.max_relative_step, 0.5);
  EXPECT_TRUE(r.geodesic_acceleration);
  EXPECT_EQ(r.stationarity_tolerance, 1e-7);
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    { std::ofstream(path) << text; }
    try {
      LoadTrustRegionOptions(path);
      ADD_FAILURE() << "accepted " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("max_iterations: 3\nscaling: diagonal\n", "/trust_region.yaml:2: key 'scaling': must be one of");
  expect_error("max_iterations: 3\n\nmax_lambda: big\n", "/trust_region.yaml:3: key 'max_lambda'");
  expect_error("bogus: 1\n", "/trust_region.yaml:1: key 'bogus': unknown key");
  // A check across fields (ValidateTrustRegionOptions) runs once the file is read: no line.
  expect_error("damping_update: multiplicative_clamped\nmin_lambda: 0\n",
               "/trust_region.yaml: TrustRegionOptions: damping_update multiplicative_clamped needs min_lambda > 0");
  TrustRegionOptions bad;
  bad.min_diagonal = 0;
  EXPECT_THROW(TrustRegionMinimizer{bad}, std::invalid_argument);
}

// The frontend loops' options (issue 18): YAML round trip and validation.
TEST(TrustRegion, FrontendPolicyOptionsRoundTrip) {
  const std::string path = std::filesystem::temp_directory_path() /
                           ("dvio_trust_region_frontend_" + std::to_string(::getpid()) + ".yaml");
  TrustRegionOptions o;
  o.scaling = TrustRegionOptions::Scaling::kDiagonal;
  o.damping_update = TrustRegionOptions::DampingUpdate::kMultiplicativeClamped;
  o.acceptance = TrustRegionOptions::Acceptance::kCostDecrease;
  o.step_norm_tolerance = 1e-7;
  o.stop_on_solver_failure = true;
  o.function_tolerance = -1;
  { std::ofstream(path) << TrustRegionOptionsYaml(o); }
  const TrustRegionOptions r = LoadTrustRegionOptions(path);
  std::filesystem::remove(path);
  EXPECT_EQ(r.scaling, TrustRegionOptions::Scaling::kDiagonal);
  EXPECT_EQ(r.damping_update, TrustRegionOptions::DampingUpdate::kMultiplicativeClamped);
  EXPECT_EQ(r.acceptance, TrustRegionOptions::Acceptance::kCostDecrease);
  EXPECT_EQ(r.step_norm_tolerance, 1e-7);
  EXPECT_TRUE(r.stop_on_solver_failure);
  EXPECT_EQ(r.function_tolerance, -1);
  EXPECT_NO_THROW(TrustRegionMinimizer{r});
  TrustRegionOptions bad = o;
  bad.min_lambda = 0;  // the clamped update needs a positive floor
  EXPECT_THROW(TrustRegionMinimizer{bad}, std::invalid_argument);
  bad = o;
  bad.step_norm_tolerance = -1;
  EXPECT_THROW(TrustRegionMinimizer{bad}, std::invalid_argument);
}

// The frontend loops' policy (coarse tracker, initializer, photometric BA): D = diag(H)
// unclamped, lambda x 4 on a rejected step and / 2 with a floor on an accepted one,
// acceptance by a strict cost decrease, stop after any step below step_norm_tolerance.
TEST(TrustRegion, ClampedMultiplicativeDampingAndStepNormStop) {
  TrustRegionOptions o;
  o.scaling = TrustRegionOptions::Scaling::kDiagonal;
  o.damping_update = TrustRegionOptions::DampingUpdate::kMultiplicativeClamped;
  o.acceptance = TrustRegionOptions::Acceptance::kCostDecrease;
  o.initial_lambda = 0.01;
  o.lambda_increase = 4;
  o.lambda_decrease = 2;
  o.min_lambda = 1e-6;
  o.max_lambda = 1e6;
  o.step_norm_tolerance = 1e-9;
  o.stop_on_solver_failure = true;
  o.function_tolerance = o.gradient_tolerance = o.parameter_tolerance = -1;
  o.stationarity_tolerance = 0;
  o.step_extension = false;
  o.max_iterations = 500;
  DenseProblem p = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  ASSERT_GT(s.iterations.size(), 5u);
  EXPECT_EQ(s.iterations[0].lambda, 0.01);
  int rejected = 0;
  for (size_t k = 0; k < s.iterations.size(); ++k) {
    const IterationSummary& it = s.iterations[k];
    EXPECT_EQ(it.step_accepted, it.cost_change > 0) << k;  // strict decrease, nothing else
    rejected += !it.step_accepted;
    if (k == 0) continue;
    const IterationSummary& prev = s.iterations[k - 1];
    const double expected = prev.step_accepted ? std::max(1e-6, prev.lambda / 2) : prev.lambda * 4;
    EXPECT_EQ(it.lambda, expected) << k;
  }
  EXPECT_GT(rejected, 0);  // both updates were exercised
  EXPECT_EQ(s.termination, "step norm tolerance reached") << s.Report();
  EXPECT_LT(s.iterations.back().step_norm, 1e-9);
  EXPECT_NEAR(p.x()(0), 1.0, 1e-6);
}

// The backend window's policy: Gauss-Newton first, lambda from lambda_restart x
// lambda_increase while steps raise the cost, / lambda_decrease after a success, D = 1 +
// diag(H), acceptance by cost non-increase, a limit on rejections in a row.
TEST(TrustRegion, MultiplicativeDampingRetriesThenGivesUp) {
  TrustRegionOptions o = Tight();
  o.initial_lambda = 0;
  o.damping_update = TrustRegionOptions::DampingUpdate::kMultiplicative;
  o.acceptance = TrustRegionOptions::Acceptance::kCostNonIncrease;
  o.scaling = TrustRegionOptions::Scaling::kShiftedDiagonal;
  o.step_extension = false;
  o.stationarity_tolerance = 0;
  o.max_consecutive_rejections = 12;
  DenseProblem p = Rosenbrock(-1.2, 1.0);  // the Gauss-Newton step lands at cost 1171 > 12.1
  const TrustRegionSummary s = TrustRegionMinimizer(o).Minimize(&p);
  ASSERT_GE(s.iterations.size(), 3u);
  EXPECT_EQ(s.iterations[0].lambda, 0.0);
  EXPECT_FALSE(s.iterations[0].step_accepted);
  EXPECT_EQ(s.iterations[1].lambda, 1e-6);
  int first_accepted = -1;
  for (size_t k = 0; k < s.iterations.size(); ++k) {
    if (s.iterations[k].step_accepted) {
      first_accepted = static_cast<int>(k);
      break;
    }
  }
  ASSERT_GT(first_accepted, 1);
  for (int k = 2; k <= first_accepted; ++k) {
    EXPECT_DOUBLE_EQ(s.iterations[k].lambda, s.iterations[k - 1].lambda * 10) << k;
  }
  const double after = s.iterations[first_accepted].lambda / 10;
  EXPECT_EQ(s.iterations[first_accepted + 1].lambda, after < 1e-6 ? 0.0 : after);
  EXPECT_TRUE(s.converged) << s.Report();
  EXPECT_NEAR(p.x()(0), 1.0, 1e-7);

  o.max_consecutive_rejections = 2;  // give up after two rejected steps
  DenseProblem q = Rosenbrock(-1.2, 1.0);
  const TrustRegionSummary g = TrustRegionMinimizer(o).Minimize(&q);
  EXPECT_FALSE(g.converged);
  EXPECT_EQ(g.termination, "no descent step found");
  EXPECT_EQ(g.iterations.size(), 2u);
  EXPECT_EQ(q.x(), Eigen::Vector2d(-1.2, 1.0));
}

}  // namespace
}  // namespace dvio
