// ImuPreintegration (Forster et al. T-RO 2017): bias Jacobians (appendix B) against numeric
// re-integration, propagated covariance (eq. 63) against Monte Carlo, end-interval
// interpolation, re-integration, bad input, and a peer's answers (GTSAM 4.3 on real V1_01).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/io/imu_data.h"
#include "tests/factors/imu_scenarios.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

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

TEST(ImuPreintegrationTest, BadFileRowsAreLocatedOrSkippedWithLog) {
  // The reader (io/imu_data.h) names file:line; with RowPolicy::kSkip the row is dropped,
  // logged, and the preintegration then spans the neighbours of the dropped sample.
  testing::TempDir dir;
  std::string text = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
  for (int k = 0; k < 20; ++k) {
    text += std::to_string(1'000'000'000LL + k * 5'000'000LL) + (k == 9 ? ",nan" : ",0.1") + ",0,0,0,0,9.81\n";
  }
  const std::string path = dir.Write("imu.csv", text);
  try {
    ReadImuCsv(path);
    ADD_FAILURE() << "NaN row accepted";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), 11);
    EXPECT_NE(std::string(e.what()).find(path + ":11"), std::string::npos) << e.what();
  }
  ImuReadOptions skip;
  skip.non_finite = RowPolicy::kSkip;
  std::vector<std::string> log;
  skip.warn = [&](const std::string& m) { log.push_back(m); };
  const auto samples = ReadImuCsv(path, skip);
  ASSERT_EQ(samples.size(), 19u);
  ASSERT_EQ(log.size(), 1u);
  const auto pim = ImuPreintegration::Integrate({}, ImuBias(), samples, samples.front().t_ns, samples.back().t_ns);
  EXPECT_NEAR(pim.dt(), 0.095, 1e-12);
  EXPECT_EQ(pim.num_steps(), 18);
  // A gap limit from ImuParams passed to the reader: error at the row after the gap.
  std::string gap_text = "#t,w_x,w_y,w_z,a_x,a_y,a_z\n1000000000,0,0,0,0,0,9.81\n1200000000,0,0,0,0,0,9.81\n";
  ImuReadOptions gap;
  gap.max_gap_ns = ImuParams{}.max_sample_gap_ns;
  EXPECT_THROW(ReadImuCsv(dir.Write("gap.csv", gap_text), gap), ParseError);
}

// ---- a peer's answers: GTSAM 4.3 PreintegratedImuMeasurements on real V1_01 ----

struct GtsamRow {
  int64_t t0, t1;
  int count;
  ImuBias bias;
  double dt;
  Eigen::Quaterniond q;
  Eigen::Vector3d dv, dp;
  Eigen::Matrix<double, 9, 9> cov;  // [dtheta, dp, dv]
  Eigen::Matrix<double, 9, 3> J_bw, J_ba;
};

std::vector<GtsamRow> ReadGtsamRows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<GtsamRow> rows;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string tok;
    while (std::getline(ss, tok, ',')) f.push_back(tok);
    EXPECT_EQ(f.size(), 20u + 81u + 54u);
    if (f.size() != 155u) continue;
    GtsamRow r;
    r.t0 = std::stoll(f[0]);
    r.t1 = std::stoll(f[1]);
    r.count = std::stoi(f[2]);
    auto d = [&](int i) { return std::stod(f[i]); };
    r.bias = ImuBias(Eigen::Vector3d(d(3), d(4), d(5)), Eigen::Vector3d(d(6), d(7), d(8)));
    r.dt = d(9);
    r.q = Eigen::Quaterniond(d(10), d(11), d(12), d(13));
    r.dv = Eigen::Vector3d(d(14), d(15), d(16));
    r.dp = Eigen::Vector3d(d(17), d(18), d(19));
    for (int i = 0; i < 81; ++i) r.cov(i / 9, i % 9) = d(20 + i);
    for (int i = 0; i < 27; ++i) r.J_bw(i / 3, i % 3) = d(101 + i);
    for (int i = 0; i < 27; ++i) r.J_ba(i / 3, i % 3) = d(128 + i);
    rows.push_back(r);
  }
  return rows;
}

TEST(ImuPreintegrationTest, AgreesWithGtsamOnRealV101) {
  DVIO_REQUIRE_DATA(vectors, "euroc/imu_test_vectors/gtsam_preintegration_V1_01.csv");
  DVIO_REQUIRE_DATA(imu_path, "euroc/V1_01_easy_head/mav0/imu0/data.csv");
  const auto imu = ReadImuCsv(imu_path);
  const auto rows = ReadGtsamRows(vectors);
  ASSERT_EQ(rows.size(), 32u);
  ImuParams params = Params(ImuIntegrationScheme::kEuler);  // GTSAM holds each sample constant
  // Permutation [dtheta, dv, dp] (dvio) <- [dtheta, dp, dv] (GTSAM).
  Eigen::Matrix<double, 9, 9> perm = Eigen::Matrix<double, 9, 9>::Zero();
  perm.block<3, 3>(0, 0).setIdentity();
  perm.block<3, 3>(3, 6).setIdentity();
  perm.block<3, 3>(6, 3).setIdentity();
  double worst_rel[5] = {0, 0, 0, 0, 0};
  for (const GtsamRow& r : rows) {
    const auto pim = ImuPreintegration::Integrate(params, r.bias, imu, r.t0, r.t1, imu_path);
    ASSERT_EQ(pim.num_steps(), r.count);
    EXPECT_NEAR(pim.dt(), r.dt, 1e-9);
    const double e_R = (SO3(r.q).inverse() * pim.delta_R()).Log().norm();
    const double e_v = (pim.delta_v() - r.dv).norm() / std::max(1.0, r.dv.norm());
    const double e_p = (pim.delta_p() - r.dp).norm() / std::max(1.0, r.dp.norm());
    // GTSAM's tangent preintegration keeps theta with dR = Exp(theta) and differentiates
    // theta; Forster's (dvio's) dtheta is the right perturbation, dR Exp(dtheta): the two
    // differ by Jr(theta) on the rotation rows (Exp(theta + d) = Exp(theta) Exp(Jr d)).
    Eigen::Matrix<double, 9, 9> P = perm;
    Eigen::Matrix<double, 9, 9> T = Eigen::Matrix<double, 9, 9>::Identity();
    T.block<3, 3>(0, 0) = SO3::RightJacobian(SO3(r.q).Log());
    P = T * P;
    const Eigen::Matrix<double, 9, 9> cov = P * r.cov * P.transpose();
    const double e_cov = (pim.covariance() - cov).norm() / cov.norm();
    Eigen::Matrix<double, 9, 6> J_dvio, J_gtsam;
    J_dvio << pim.d_R_d_bg(), Eigen::Matrix3d::Zero(), pim.d_v_d_bg(), pim.d_v_d_ba(), pim.d_p_d_bg(),
        pim.d_p_d_ba();
    J_gtsam << P * r.J_bw, P * r.J_ba;
    const double e_J = (J_dvio - J_gtsam).norm() / J_gtsam.norm();
    EXPECT_LT(e_R, 1e-5) << r.t0 << " count " << r.count;
    EXPECT_LT(e_v, 1e-5) << r.t0 << " count " << r.count;
    EXPECT_LT(e_p, 1e-5) << r.t0 << " count " << r.count;
    EXPECT_LT(e_cov, 1e-4) << r.t0 << " count " << r.count;
    EXPECT_LT(e_J, 1e-4) << r.t0 << " count " << r.count;
    const double errs[5] = {e_R, e_v, e_p, e_cov, e_J};
    for (int i = 0; i < 5; ++i) worst_rel[i] = std::max(worst_rel[i], errs[i]);
  }
  std::printf("GTSAM agreement over 32 windows (worst): dR %.2e rad, dv %.2e, dp %.2e (rel), cov %.2e, "
              "bias Jacobians %.2e (rel. Frobenius)\n",
              worst_rel[0], worst_rel[1], worst_rel[2], worst_rel[3], worst_rel[4]);
}

}  // namespace
}  // namespace dvio
