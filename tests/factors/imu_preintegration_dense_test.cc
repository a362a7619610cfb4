// ImuPreintegration's optimized step (block-wise, t_i-frame covariance, closed forms) against a
// straightforward dense reference of Forster et al. T-RO 2017: the full 9x9 A and 9x6 B of
// eq. 62 in Forster's own (t_k-frame) error coordinates, Sigma <- A Sigma A^T + B Q B^T
// (eq. 63, Q = diag(sigma_g^2 I, sigma_a^2 I)), and the bias Jacobians as the 9x6 recursion
// J <- A J + F (appendix B, eq. 69-70, F = d step / d bias at a fixed state), both schemes.
// Random inputs with large rates, non-uniform intervals; Integrate, streaming
// (AddMeasurement) and Reintegrate paths; every 3x3 block to 1e-12 relative.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/graph/so3.h"

namespace dvio {
namespace {

using Matrix9 = Eigen::Matrix<double, 9, 9>;
using Matrix96 = Eigen::Matrix<double, 9, 6>;
using Eigen::Matrix3d;
using Eigen::Vector3d;

struct DenseState {
  Matrix3d R = Matrix3d::Identity();
  Vector3d v = Vector3d::Zero(), p = Vector3d::Zero();
  Matrix9 P = Matrix9::Zero();
  Matrix96 J = Matrix96::Zero();  // rows [theta, v, p], columns [b_g, b_a]
};

// The header's scheme definitions, written out with full matrices (no block tricks).
DenseState DenseReference(const ImuParams& params, const ImuBias& bias, const std::vector<ImuSample>& s) {
  const bool midpoint = params.scheme == ImuIntegrationScheme::kMidpoint;
  DenseState x;
  for (size_t k = 0; k + 1 < s.size(); ++k) {
    const double dt = 1e-9 * static_cast<double>(s[k + 1].t_ns - s[k].t_ns);
    const Vector3d w = (midpoint ? 0.5 * (s[k].gyro_rad_s + s[k + 1].gyro_rad_s) : s[k].gyro_rad_s) - bias.gyro;
    const Matrix3d dR = SO3::Exp(w * dt).matrix();
    const Matrix3d Jr = SO3::RightJacobian(w * dt);
    const Vector3d a0 = s[k].accel_m_s2 - bias.accel, a1 = s[k + 1].accel_m_s2 - bias.accel;
    const Vector3d a = midpoint ? Vector3d(0.5 * (a0 + dR * a1)) : a0;
    const Matrix3d I = Matrix3d::Identity();

    Matrix9 A = Matrix9::Identity();
    A.block<3, 3>(0, 0) = dR.transpose();
    A.block<3, 3>(3, 0) = -x.R * SO3::Hat(a) * dt;
    A.block<3, 3>(6, 0) = -0.5 * x.R * SO3::Hat(a) * dt * dt;
    A.block<3, 3>(6, 3) = I * dt;
    Matrix96 B = Matrix96::Zero();
    B.block<3, 3>(0, 0) = Jr * dt;
    B.block<3, 3>(3, 3) = x.R * dt;
    B.block<3, 3>(6, 3) = 0.5 * x.R * dt * dt;
    Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
    Q.diagonal() << Vector3d::Constant(std::pow(params.GyroSigma(dt), 2)),
        Vector3d::Constant(std::pow(params.AccelSigma(dt), 2));
    Matrix9 Q_int = Matrix9::Zero();
    Q_int.block<3, 3>(6, 6) = I * params.integration_noise_density * params.integration_noise_density * dt;

    // d step / d bias at a fixed state (the derivative of a included for the midpoint).
    Matrix96 F = Matrix96::Zero();
    F.block<3, 3>(0, 0) = -Jr * dt;
    if (midpoint) {
      const Matrix3d R_da_dbg = x.R * (0.5 * dt) * dR * SO3::Hat(a1) * Jr;
      const Matrix3d R_da_dba = -0.5 * (x.R + x.R * dR);
      F.block<3, 3>(3, 0) = R_da_dbg * dt;
      F.block<3, 3>(6, 0) = R_da_dbg * 0.5 * dt * dt;
      F.block<3, 3>(3, 3) = R_da_dba * dt;
      F.block<3, 3>(6, 3) = R_da_dba * 0.5 * dt * dt;
    } else {
      F.block<3, 3>(3, 3) = -x.R * dt;
      F.block<3, 3>(6, 3) = -0.5 * x.R * dt * dt;
    }

    x.P = A * x.P * A.transpose() + B * Q * B.transpose() + Q_int;
    x.J = A * x.J + F;
    x.p += x.v * dt + 0.5 * x.R * a * dt * dt;
    x.v += x.R * a * dt;
    x.R = x.R * dR;
  }
  return x;
}

std::vector<ImuSample> RandomSamples(std::mt19937* rng, int n, double max_rate, double max_accel) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int64_t> gap(1'000'000, 9'000'000);  // 1-9 ms, non-uniform
  std::vector<ImuSample> s(n);
  int64_t t = 1'700'000'000'000'000'000LL;
  for (int k = 0; k < n; ++k) {
    s[k].t_ns = t;
    t += gap(*rng);
    s[k].gyro_rad_s = max_rate * Vector3d(u(*rng), u(*rng), u(*rng));
    s[k].accel_m_s2 = max_accel * Vector3d(u(*rng), u(*rng), u(*rng)) + Vector3d(0, 0, 9.81);
  }
  return s;
}

double Rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& ref) {
  const double n = ref.norm();
  return n > 0.0 ? (a - ref).norm() / n : a.norm();
}

// Every 3x3 block (and the means) to `tol` relative; returns the worst.
double ExpectMatchesDense(const ImuPreintegration& pim, const DenseState& d, double tol, const char* what) {
  double worst = 0.0;
  auto check = [&](const Eigen::MatrixXd& a, const Eigen::MatrixXd& ref, const std::string& name) {
    const double e = Rel(a, ref);
    worst = std::max(worst, e);
    EXPECT_LT(e, tol) << what << ": " << name << "\noptimized\n" << a << "\ndense\n" << ref;
  };
  check(pim.delta_R_matrix(), d.R, "dR");
  check(pim.delta_v(), d.v, "dv");
  check(pim.delta_p(), d.p, "dp");
  const Matrix9 P = pim.covariance();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      check(P.block<3, 3>(3 * r, 3 * c), d.P.block<3, 3>(3 * r, 3 * c),
            "covariance block (" + std::to_string(r) + "," + std::to_string(c) + ")");
    }
  }
  EXPECT_EQ(((P - P.transpose()).cwiseAbs().maxCoeff()), 0.0) << what << ": covariance not exactly symmetric";
  check(pim.d_R_d_bg(), d.J.block<3, 3>(0, 0), "d_R_d_bg");
  check(pim.d_v_d_bg(), d.J.block<3, 3>(3, 0), "d_v_d_bg");
  check(pim.d_v_d_ba(), d.J.block<3, 3>(3, 3), "d_v_d_ba");
  check(pim.d_p_d_bg(), d.J.block<3, 3>(6, 0), "d_p_d_bg");
  check(pim.d_p_d_ba(), d.J.block<3, 3>(6, 3), "d_p_d_ba");
  EXPECT_EQ((d.J.block<3, 3>(0, 3).norm()), 0.0);  // dR does not depend on b_a
  return worst;
}

TEST(ImuPreintegrationDenseTest, OptimizedStepMatchesDenseReference) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Case {
    int n;
    double max_rate, max_accel;
    double integration_noise;
  };
  // Large rates (up to ~3 rad/s, a few degrees per step), tiny rates (the small-angle
  // branch of Exp/Jr), short and long windows, with and without integration noise.
  const Case cases[] = {{201, 3.0, 15.0, 0.0}, {11, 3.0, 15.0, 1e-3}, {301, 0.5, 3.0, 1e-4}, {60, 1e-6, 2.0, 0.0}};
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    double worst = 0.0;
    for (const Case& c : cases) {
      for (int rep = 0; rep < 3; ++rep) {
        ImuParams params;
        params.scheme = scheme;
        params.max_sample_gap_ns = 0;
        params.integration_noise_density = c.integration_noise;
        params.gyro_noise_inflation = 1.0 + rep;
        params.accel_noise_inflation = 2.0 - 0.5 * rep;
        const ImuBias bias(0.05 * Vector3d(u(rng), u(rng), u(rng)), 0.3 * Vector3d(u(rng), u(rng), u(rng)));
        const auto samples = RandomSamples(&rng, c.n, c.max_rate, c.max_accel);
        const std::string name = std::string(ImuIntegrationSchemeName(scheme)) + " n=" + std::to_string(c.n) +
                                 " rate=" + std::to_string(c.max_rate);

        // Batch.
        const ImuPreintegration batch =
            ImuPreintegration::Integrate(params, bias, samples, samples.front().t_ns, samples.back().t_ns);
        ASSERT_EQ(batch.num_steps(), c.n - 1);
        worst = std::max(worst, ExpectMatchesDense(batch, DenseReference(params, bias, samples), 1e-12,
                                                   (name + " Integrate").c_str()));
        // Streaming.
        ImuPreintegration stream(params, bias);
        for (const ImuSample& s : samples) stream.AddMeasurement(s);
        worst = std::max(worst, ExpectMatchesDense(stream, DenseReference(params, bias, samples), 1e-12,
                                                   (name + " AddMeasurement").c_str()));
        // Re-integration at another bias (also after streaming).
        const ImuBias moved(bias.gyro + 0.02 * Vector3d(u(rng), u(rng), u(rng)),
                            bias.accel + 0.2 * Vector3d(u(rng), u(rng), u(rng)));
        stream.Reintegrate(moved);
        worst = std::max(worst, ExpectMatchesDense(stream, DenseReference(params, moved, samples), 1e-12,
                                                   (name + " Reintegrate").c_str()));
      }
    }
    std::printf("%s: optimized vs dense reference, worst relative block difference %.2e\n",
                ImuIntegrationSchemeName(scheme), worst);
  }
}

// ExpAndRightJacobian (series below |phi| = 0.5, closed form above) against graph/so3.h.
TEST(ImuPreintegrationDenseTest, ExpAndRightJacobianMatchSo3) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double norm : {0.0, 1e-9, 1e-5, 1e-3, 0.05, 0.3, 0.4999, 0.5, 0.5001, 1.0, 2.5}) {
    for (int rep = 0; rep < 5; ++rep) {
      const Vector3d phi = norm * Vector3d(u(rng), u(rng), u(rng)).normalized();
      Matrix3d R, Jr;
      ExpAndRightJacobian(phi, &R, &Jr);
      EXPECT_LT((R - SO3::Exp(phi).matrix()).cwiseAbs().maxCoeff(), 1e-15) << phi.transpose();
      EXPECT_LT((Jr - SO3::RightJacobian(phi)).cwiseAbs().maxCoeff(), 1e-15) << phi.transpose();
    }
  }
}

}  // namespace
}  // namespace dvio
