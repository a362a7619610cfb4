// ImuPreintegration (Forster et al. T-RO 2017): bias Jacobians (appendix B) against numeric
// re-integration, propagated covariance (eq. 63) against Monte Carlo, end-interval
// interpolation, re-integration, bad input. Files (the IMU reader, GTSAM's answers on real
// V1_01): imu_preintegration_io_test.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dvio/factors/imu_preintegration.h"
#include "tests/factors/imu_scenarios.h"

namespace dvio {
namespace {

using testing::ImuScenario;
using Vector9 = Eigen::Matrix<double, 9, 1>;

const ImuBias kBias(Eigen::Vector3d(0.01, -0.02, 0.015), Eigen::Vector3d(0.1, -0.05, 0.2));

ImuParams Params(ImuIntegrationScheme scheme) {
  ImuParams p;
  p.scheme = scheme;
  return p;
}

// [Log(a.dR^T b.dR), b.dv - a.dv, b.dp - a.dp]
Vector9 Difference(const ImuPreintegration& a, const ImuPreintegration& b) {
  Vector9 d;
  d << (a.delta_R().inverse() * b.delta_R()).Log(), b.delta_v() - a.delta_v(), b.delta_p() - a.delta_p();
  return d;
}

TEST(ImuPreintegrationTest, BiasJacobiansMatchNumericReintegration) {
  const ImuScenario s = testing::FigureEightScenario();
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    const ImuParams params = Params(scheme);
    const auto samples = s.Samples(0.005, 2.0, params.gravity_w, kBias);
    const ImuPreintegration pim = ImuPreintegration::Integrate(params, kBias, samples, 12'300'000, 1'512'300'000);
    Eigen::Matrix<double, 9, 6> analytic = Eigen::Matrix<double, 9, 6>::Zero();
    analytic.block<3, 3>(0, 0) = pim.d_R_d_bg();
    analytic.block<3, 3>(3, 0) = pim.d_v_d_bg();
    analytic.block<3, 3>(3, 3) = pim.d_v_d_ba();
    analytic.block<3, 3>(6, 0) = pim.d_p_d_bg();
    analytic.block<3, 3>(6, 3) = pim.d_p_d_ba();
    Eigen::Matrix<double, 9, 6> numeric;
    const double h = 1e-5;
    for (int k = 0; k < 6; ++k) {
      ImuBias plus = kBias, minus = kBias;
      ImuBias::Tangent e = ImuBias::Tangent::Zero();
      e(k) = h;
      plus = kBias.Retract(e);
      minus = kBias.Retract(-e);
      ImuPreintegration p_plus = pim, p_minus = pim;
      p_plus.Reintegrate(plus);
      p_minus.Reintegrate(minus);
      numeric.col(k) = (Difference(pim, p_plus) - Difference(pim, p_minus)) / (2 * h);
    }
    const double err = (analytic - numeric).cwiseAbs().maxCoeff();
    EXPECT_LT(err, 1e-6 * std::max(1.0, numeric.cwiseAbs().maxCoeff()))
        << ImuIntegrationSchemeName(scheme) << "\nanalytic\n" << analytic << "\nnumeric\n" << numeric;
    EXPECT_GT(numeric.cwiseAbs().maxCoeff(), 0.1);  // non-trivial (1.5 s window)
    // The first-order correction predicts a re-integration at a nearby bias well.
    const ImuBias moved = kBias.Retract((ImuBias::Tangent() << 2e-3, -1e-3, 1e-3, 0.05, -0.03, 0.02).finished());
    ImuPreintegration re = pim;
    re.Reintegrate(moved);
    const Eigen::Vector3d dv_err = pim.CorrectedDeltaV(moved) - re.delta_v();
    const Eigen::Vector3d dp_err = pim.CorrectedDeltaP(moved) - re.delta_p();
    const double dR_err = (pim.CorrectedDeltaR(moved).inverse() * re.delta_R()).Log().norm();
    EXPECT_LT(dR_err, 1e-5);
    EXPECT_LT(dv_err.norm(), 1e-4);
    EXPECT_LT(dp_err.norm(), 1e-4);
  }
}

TEST(ImuPreintegrationTest, CovarianceMatchesMonteCarlo) {
  const ImuScenario s = testing::FigureEightScenario();
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    ImuParams params = Params(scheme);
    params.gyro_noise_density = 1e-3;   // larger noise: well above the discretization error
    params.accel_noise_density = 1e-2;
    const double dt = 0.005;
    const auto clean = s.Samples(dt, 0.6, params.gravity_w, kBias);
    const int64_t t1 = 500'000'000;
    const ImuPreintegration ref = ImuPreintegration::Integrate(params, kBias, clean, 0, t1);
    std::mt19937 rng(7);
    std::normal_distribution<double> n01(0.0, 1.0);
    const double sg = params.GyroSigma(dt), sa = params.AccelSigma(dt);
    const int runs = 3000;
    Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();
    for (int r = 0; r < runs; ++r) {
      auto noisy = clean;
      for (auto& x : noisy) {
        for (int i = 0; i < 3; ++i) {
          x.gyro_rad_s(i) += sg * n01(rng);
          x.accel_m_s2(i) += sa * n01(rng);
        }
      }
      const Vector9 d = Difference(ref, ImuPreintegration::Integrate(params, kBias, noisy, 0, t1));
      cov += d * d.transpose() / runs;
    }
    const Eigen::Matrix<double, 9, 9>& P = ref.covariance();
    for (int i = 0; i < 9; ++i) {
      // 3000 runs: the sample variance has ~2.6 % standard error.
      EXPECT_NEAR(cov(i, i) / P(i, i), 1.0, 0.12) << ImuIntegrationSchemeName(scheme) << " diagonal " << i;
    }
    // Cross-covariances (theta-v, v-p) are substantial here; check them in correlation units.
    for (int i = 0; i < 9; ++i) {
      for (int j = 0; j < i; ++j) {
        const double rho_mc = cov(i, j) / std::sqrt(cov(i, i) * cov(j, j));
        const double rho = P(i, j) / std::sqrt(P(i, i) * P(j, j));
        EXPECT_NEAR(rho_mc, rho, 0.08) << ImuIntegrationSchemeName(scheme) << " (" << i << "," << j << ")";
      }
    }
  }
}

TEST(ImuPreintegrationTest, EndIntervalsAreInterpolated) {
  // Splitting [t0, t2] at an arbitrary t1 (not a sample time) and composing the two
  // halves equals integrating [t0, t2] when the interpolated knot lies on the true
  // (piecewise linear) signal: check with a signal linear in time, Euler and midpoint.
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    const ImuParams params = Params(scheme);
    std::vector<ImuSample> samples;
    for (int k = 0; k <= 100; ++k) {
      ImuSample x;
      x.t_ns = k * 5'000'000LL;
      const double t = 5e-3 * k;
      x.gyro_rad_s = Eigen::Vector3d(0.1 + 0.2 * t, -0.3, 0.05 * t);
      x.accel_m_s2 = Eigen::Vector3d(0.5 * t, 9.81, -1.0 + t);
      samples.push_back(x);
    }
    const int64_t t0 = 1'234'567, t1 = 201'234'567, t2 = 401'000'001;
    const auto whole = ImuPreintegration::Integrate(params, ImuBias(), samples, t0, t2);
    const auto a = ImuPreintegration::Integrate(params, ImuBias(), samples, t0, t1);
    const auto b = ImuPreintegration::Integrate(params, ImuBias(), samples, t1, t2);
    EXPECT_NEAR(whole.dt(), 1e-9 * (t2 - t0), 1e-15);
    EXPECT_EQ(whole.num_steps(), 81);  // samples 1..80 inside, plus the two partial intervals
    // Composition (Forster eq. 33 applied twice with zero gravity and velocity).
    const SO3 R = a.delta_R() * b.delta_R();
    const Eigen::Vector3d v = a.delta_v() + a.delta_R() * b.delta_v();
    const Eigen::Vector3d p = a.delta_p() + a.delta_v() * b.dt() + a.delta_R() * b.delta_p();
    if (scheme == ImuIntegrationScheme::kMidpoint) {
      // Equal up to the O(dt^3) local error of one midpoint step (non-commuting rotations).
      EXPECT_LT((R.inverse() * whole.delta_R()).Log().norm(), 1e-8);
      EXPECT_LT((v - whole.delta_v()).norm(), 1e-6);
      EXPECT_LT((p - whole.delta_p()).norm(), 1e-6);
    } else {
      // Euler holds the knot value: splitting adds one knot, a change of O(dt^2 * slope).
      EXPECT_LT((v - whole.delta_v()).norm(), 1e-4);
      EXPECT_LT((p - whole.delta_p()).norm(), 1e-4);
    }
    // Streaming API gives the same as the batch one on sample-aligned intervals.
    ImuPreintegration stream(params, ImuBias());
    for (int k = 10; k <= 60; ++k) stream.AddMeasurement(samples[k]);
    const auto batch = ImuPreintegration::Integrate(params, ImuBias(), samples, samples[10].t_ns, samples[60].t_ns);
    EXPECT_LT(Difference(batch, stream).norm(), 1e-14);
    EXPECT_LT((batch.covariance() - stream.covariance()).norm(), 1e-18);
  }
}

TEST(ImuPreintegrationTest, MaybeReintegrateUsesThresholds) {
  const ImuScenario s = testing::CircleScenario();
  ImuParams params;
  const auto samples = s.Samples(0.005, 1.0, params.gravity_w, kBias);
  ImuPreintegration pim = ImuPreintegration::Integrate(params, ImuBias(), samples, 0, 800'000'000);
  ImuBias small(Eigen::Vector3d(0.5 * params.reintegrate_gyro_bias_threshold, 0, 0), Eigen::Vector3d::Zero());
  EXPECT_FALSE(pim.MaybeReintegrate(small));
  EXPECT_TRUE(pim.bias_lin().gyro.isZero());
  EXPECT_TRUE(pim.MaybeReintegrate(kBias));
  EXPECT_TRUE(pim.bias_lin().gyro.isApprox(kBias.gyro));
  const auto fresh = ImuPreintegration::Integrate(params, kBias, samples, 0, 800'000'000);
  EXPECT_LT(Difference(fresh, pim).norm(), 1e-15);
}

// ---- bad input ----

std::vector<ImuSample> Stream(int n = 50) {
  std::vector<ImuSample> out(n);
  for (int k = 0; k < n; ++k) {
    out[k].t_ns = 1'000'000'000LL + k * 5'000'000LL;
    out[k].accel_m_s2 = Eigen::Vector3d(0, 0, 9.81);
  }
  return out;
}

void ExpectError(const std::vector<ImuSample>& samples, const std::string& what, const ImuParams& params = {}) {
  try {
    ImuPreintegration::Integrate(params, ImuBias(), samples, samples.front().t_ns + 1, samples.back().t_ns - 1,
                                 "test.csv");
    ADD_FAILURE() << "no error for " << what;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("test.csv"), std::string::npos) << e.what();
  }
}

TEST(ImuPreintegrationTest, BadInputIsAnErrorNamingSampleAndTime) {
  auto s = Stream();
  s[20].gyro_rad_s.y() = std::nan("");
  ExpectError(s, "sample 20 (t = 1100000000 ns): non-finite");
  s = Stream();
  s[7].accel_m_s2.z() = INFINITY;
  ExpectError(s, "sample 7 (t = 1035000000 ns): non-finite");
  s = Stream();
  s[30].t_ns = s[29].t_ns;
  ExpectError(s, "sample 30 (t = 1145000000 ns): timestamp duplicates");
  s = Stream();
  s[30].t_ns = s[29].t_ns - 1;
  ExpectError(s, "timestamp is before the previous one");
  s = Stream();
  for (size_t k = 25; k < s.size(); ++k) s[k].t_ns += 100'000'000;  // a 105 ms gap
  ExpectError(s, "sample 25 (t = 1225000000 ns): gap of 105000000 ns");
  ImuParams no_limit;
  no_limit.max_sample_gap_ns = 0;
  EXPECT_NO_THROW(ImuPreintegration::Integrate(no_limit, ImuBias(), s, s.front().t_ns, s.back().t_ns));
  // Coverage and interval.
  s = Stream();
  EXPECT_THROW(ImuPreintegration::Integrate({}, ImuBias(), s, s.front().t_ns - 1, s.back().t_ns),
               std::invalid_argument);
  EXPECT_THROW(ImuPreintegration::Integrate({}, ImuBias(), s, s.front().t_ns, s.back().t_ns + 1),
               std::invalid_argument);
  EXPECT_THROW(ImuPreintegration::Integrate({}, ImuBias(), s, s[5].t_ns, s[5].t_ns), std::invalid_argument);
  EXPECT_THROW(ImuPreintegration::Integrate({}, ImuBias(), {}, 0, 1), std::invalid_argument);
  // Streaming API: same checks.
  ImuPreintegration pim(ImuParams{}, ImuBias());
  pim.AddMeasurement(s[0]);
  EXPECT_THROW(pim.AddMeasurement(s[0]), std::invalid_argument);
  ImuSample bad = s[1];
  bad.gyro_rad_s.x() = std::nan("");
  EXPECT_THROW(pim.AddMeasurement(bad), std::invalid_argument);
  EXPECT_NO_THROW(pim.AddMeasurement(s[1]));
}

}  // namespace
}  // namespace dvio
