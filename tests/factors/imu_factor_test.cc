// ImuFactor (Forster T-RO 2017 eq. 45) and BiasRandomWalkFactor: Jacobian checker on every
// block at random states with large residuals; zero residual on exact analytic scenarios
// with the true bias, and the error-vs-sample-interval table for both schemes.
#include <gtest/gtest.h>

#include <cstdio>

#include "dvio/factors/imu_factor.h"
#include "tests/factors/imu_scenarios.h"
#include "tests/support/factor_checks.h"

namespace dvio {
namespace {

using testing::ExpectJacobiansOk;
using testing::ImuScenario;

const ImuBias kTrueBias(Eigen::Vector3d(0.01, -0.02, 0.015), Eigen::Vector3d(0.1, -0.05, 0.2));

ImuParams Params(ImuIntegrationScheme scheme) {
  ImuParams p;
  p.scheme = scheme;
  return p;
}

Values StateValues(const ImuScenario& s, double t_i, double t_j, const ImuBias& bias) {
  Values v;
  const NavState a = s.State(t_i), b = s.State(t_j);
  v.Insert(X(0), SE3(a.R_w_b, a.p_w_b));
  v.Insert(V(0), a.v_w_b);
  v.Insert(X(1), SE3(b.R_w_b, b.p_w_b));
  v.Insert(V(1), b.v_w_b);
  v.Insert(B(0), bias);
  return v;
}

ImuFactor MakeFactor(const ImuScenario& s, const ImuParams& params, double dt_sample, double t_i, double t_j,
                     const ImuBias& bias_lin) {
  const auto samples = s.Samples(dt_sample, t_j + 0.1, params.gravity_w, kTrueBias);
  return ImuFactor(X(0), V(0), X(1), V(1), B(0),
                   ImuPreintegration::Integrate(params, bias_lin, samples, static_cast<int64_t>(t_i * 1e9),
                                                static_cast<int64_t>(t_j * 1e9)));
}

TEST(ImuFactorTest, JacobiansAtRandomStatesWithLargeResiduals) {
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    for (const ImuScenario& s : {testing::ConstantRateScenario(), testing::FigureEightScenario()}) {
      // Bias linearization point away from the truth so the bias correction is active.
      const ImuBias lin(kTrueBias.gyro + Eigen::Vector3d(0.003, -0.002, 0.001),
                        kTrueBias.accel + Eigen::Vector3d(-0.05, 0.02, 0.04));
      const ImuFactor f = MakeFactor(s, Params(scheme), 0.005, 0.0123, 1.5123, lin);
      const Values truth = StateValues(s, 0.0123, 1.5123, kTrueBias);
      for (double sigma : {0.3, 1.0}) {
        const double worst = ExpectJacobiansOk(f, truth, 5, sigma);
        EXPECT_LT(worst, 1e-5) << s.name;
        EXPECT_GT(worst, 0.0);  // the checker compared non-trivial blocks
      }
      // Large residuals really were exercised.
      const Values far = RandomlyPerturbed(truth, 1.0, 1000);
      EXPECT_GT(f.UnwhitenedResidual(far).norm(), 0.5);
    }
  }
}

TEST(ImuFactorTest, BiasRandomWalkFactor) {
  ImuParams params;
  const BiasRandomWalkFactor f(B(0), B(1), 0.25, params);
  Values v;
  v.Insert(B(0), kTrueBias);
  v.Insert(B(1), ImuBias(Eigen::Vector3d(0.02, 0.0, -0.01), Eigen::Vector3d(0.3, 0.1, -0.1)));
  ExpectJacobiansOk(f, v, 5, 1.0);
  // Covariance diag(sigma_rw^2 dt).
  const Eigen::MatrixXd cov = f.noise_model().covariance();
  EXPECT_NEAR(cov(0, 0), params.gyro_random_walk * params.gyro_random_walk * 0.25, 1e-20);
  EXPECT_NEAR(cov(5, 5), params.accel_random_walk * params.accel_random_walk * 0.25, 1e-15);
  EXPECT_NEAR(cov(0, 5), 0.0, 1e-30);
  EXPECT_TRUE(f.UnwhitenedResidual(v).isApprox(v.at<ImuBias>(B(1)).vector() - kTrueBias.vector()));
  EXPECT_THROW(BiasRandomWalkFactor(B(0), B(1), 0.0, params), std::invalid_argument);
}

TEST(ImuFactorTest, ResidualIsZeroOnExactScenariosAndShrinksWithSampleInterval) {
  std::printf("scenario       scheme    dt[ms]   |r_R| [rad]   |r_v| [m/s]   |r_p| [m]   (1 s window, t_i=0.0123 s)\n");
  for (const ImuScenario& s :
       {testing::ConstantRateScenario(), testing::CircleScenario(), testing::FigureEightScenario()}) {
    for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
      double previous = -1.0;
      for (double dt : {0.01, 0.005, 0.0025, 0.00125}) {
        const ImuFactor f = MakeFactor(s, Params(scheme), dt, 0.0123, 1.0123, kTrueBias);
        const Values truth = StateValues(s, 0.0123, 1.0123, kTrueBias);
        const Eigen::VectorXd r = f.UnwhitenedResidual(truth);
        const double err = r.norm();
        std::printf("%-14s %-9s %6.3f   %.3e     %.3e     %.3e\n", s.name.c_str(), ImuIntegrationSchemeName(scheme),
                    dt * 1e3, r.head<3>().norm(), r.segment<3>(3).norm(), r.tail<3>().norm());
        if (s.name == "constant_rate" && scheme == ImuIntegrationScheme::kEuler) {
          // Euler with a constant rate is exact in rotation; the force rotates though.
          EXPECT_LT(r.head<3>().norm(), 1e-9);
        }
        // 200 Hz (the EuRoC rate): near zero. Bounds are ~5x the measured values.
        if (dt == 0.005) {
          EXPECT_LT(err, scheme == ImuIntegrationScheme::kMidpoint ? 5e-5 : 5e-2) << s.name;
        }
        if (s.name == "constant_rate") {
          // The world specific force is constant here, so both schemes are exact up to the
          // interpolated end intervals: no convergence order to test, only near zero.
          EXPECT_LT(err, 1e-6);
        } else if (previous > 0.0) {
          // Convergence order: Euler first order (ratio ~2 per halving), midpoint second (~4).
          const double ratio = previous / err;
          EXPECT_GT(ratio, scheme == ImuIntegrationScheme::kMidpoint ? 3.0 : 1.7)
              << s.name << " " << ImuIntegrationSchemeName(scheme) << " dt " << dt;
        }
        previous = err;
      }
    }
  }
}

TEST(ImuFactorTest, ReintegratedFactorPastThreshold) {
  const ImuScenario s = testing::FigureEightScenario();
  ImuParams params = Params(ImuIntegrationScheme::kMidpoint);
  const ImuFactor f = MakeFactor(s, params, 0.005, 0.0, 1.0, ImuBias());
  EXPECT_EQ(f.Reintegrated(ImuBias(Eigen::Vector3d::Constant(1e-4), Eigen::Vector3d::Zero())), nullptr);
  const auto g = f.Reintegrated(kTrueBias);
  ASSERT_NE(g, nullptr);
  const Values truth = StateValues(s, 0.0, 1.0, kTrueBias);
  // Re-integrated at the true bias: residual at the truth is discretization only, and
  // clearly smaller than the first-order correction from a far linearization point.
  EXPECT_LT(g->UnwhitenedResidual(truth).norm(), 5e-5);
  EXPECT_LT(g->UnwhitenedResidual(truth).norm(), f.UnwhitenedResidual(truth).norm());
  EXPECT_EQ(g->keys(), f.keys());
}

}  // namespace
}  // namespace dvio
