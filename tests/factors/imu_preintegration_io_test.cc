// ImuPreintegration on what the readers give it (tests of factors/ that read files, so this
// executable links io/ too: factors_io_tests): rows the IMU reader drops, and a peer's
// answers (GTSAM 4.3 PreintegratedImuMeasurements on real V1_01 windows).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/io/imu_data.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

ImuParams Params(ImuIntegrationScheme scheme) {
  ImuParams p;
  p.scheme = scheme;
  return p;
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
