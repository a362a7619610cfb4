// Spline trajectory and analytic IMU: derivative checks, the IMU-integration consistency
// check of issue 5 (noise-free IMU integrated with RK4 reproduces the ground truth to
// < 1 mm over 10 s), fits to real EuRoC ground truth, and bad-input errors.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "dvio/io/ground_truth.h"
#include "dvio/synth/imu_simulator.h"
#include "dvio/synth/trajectory.h"
#include "tests/support/test_data.h"

namespace dvio::synth {
namespace {

constexpr int64_t kT0 = 1'403'715'273'262'142'976;

TEST(SplineTrajectory, DerivativesMatchFiniteDifferences) {
  const SplineTrajectory traj = MakeProceduralFlight({}, kT0, 10.0);
  const double h = 1e-5;
  for (double t : {0.013, 1.7, 3.33, 5.0, 7.91, 9.5}) {
    const KinematicState s = traj.EvaluateSeconds(t);
    const KinematicState sp = traj.EvaluateSeconds(t + h), sm = traj.EvaluateSeconds(t - h);
    const Eigen::Vector3d v_num =
        (sp.T_w_b.translation() - sm.T_w_b.translation()) / (2 * h);
    const Eigen::Vector3d a_num = (sp.v_w - sm.v_w) / (2 * h);
    const Eigen::Vector3d omega_num =
        (sm.T_w_b.rotation().inverse() * sp.T_w_b.rotation()).Log() / (2 * h);
    EXPECT_LT((v_num - s.v_w).norm(), 1e-6) << "t " << t;
    EXPECT_LT((a_num - s.a_w).norm(), 1e-4) << "t " << t;
    EXPECT_LT((omega_num - s.omega_b).norm(), 1e-6) << "t " << t;
  }
}

TEST(SplineTrajectory, ProceduralFlightIsEuRoCLikeAndFitted) {
  const SplineTrajectory traj = MakeProceduralFlight({}, kT0, 10.0);
  EXPECT_EQ(traj.begin_ns(), kT0);
  EXPECT_EQ(traj.end_ns(), kT0 + 10'000'000'000);
  EXPECT_LT(traj.fit_report().position_rms_m, 1e-3);
  EXPECT_LT(traj.fit_report().rotation_rms_rad, 1e-3);
  double max_speed = 0.0, max_rate = 0.0;
  for (double t = 0.0; t <= 10.0; t += 0.01) {
    const KinematicState s = traj.EvaluateSeconds(t);
    max_speed = std::max(max_speed, s.v_w.norm());
    max_rate = std::max(max_rate, s.omega_b.norm());
  }
  EXPECT_GT(max_speed, 0.4);
  EXPECT_LT(max_speed, 1.5);
  EXPECT_GT(max_rate, 0.3);
  EXPECT_LT(max_rate, 1.5);
  // Starts at rest on the floor.
  EXPECT_LT(traj.EvaluateSeconds(0.0).v_w.norm(), 1e-3);
  EXPECT_LT(traj.EvaluateSeconds(0.0).T_w_b.translation().z(), 0.3);
}

// RK4 over (R, p, v) driven by the generated 200 Hz samples: a step of 2 samples uses the
// samples at t, t + h/2 and t + h (h = 10 ms).
struct NavState {
  Eigen::Quaterniond q;
  Eigen::Vector3d p, v;
};

NavState Rk4Step(const NavState& x, const SimulatedImuSample& s0, const SimulatedImuSample& s1,
                 const SimulatedImuSample& s2, double h, double g) {
  const Eigen::Vector3d g_w(0, 0, -g);
  struct Deriv {
    Eigen::Vector4d dq;
    Eigen::Vector3d dp, dv;
  };
  auto f = [&](const Eigen::Quaterniond& q, const Eigen::Vector3d& v, const SimulatedImuSample& s) {
    Deriv d;
    const Eigen::Quaterniond omega(0.0, s.gyro_rad_s.x(), s.gyro_rad_s.y(), s.gyro_rad_s.z());
    d.dq = 0.5 * (q * omega).coeffs();
    d.dp = v;
    d.dv = q.normalized() * s.accel_m_s2 + g_w;
    return d;
  };
  auto add = [](const NavState& x, const Deriv& d, double a) {
    NavState y;
    y.q.coeffs() = x.q.coeffs() + a * d.dq;
    y.p = x.p + a * d.dp;
    y.v = x.v + a * d.dv;
    return y;
  };
  const Deriv k1 = f(x.q, x.v, s0);
  const NavState x2 = add(x, k1, h / 2);
  const Deriv k2 = f(x2.q, x2.v, s1);
  const NavState x3 = add(x, k2, h / 2);
  const Deriv k3 = f(x3.q, x3.v, s1);
  const NavState x4 = add(x, k3, h);
  const Deriv k4 = f(x4.q, x4.v, s2);
  NavState y;
  y.q.coeffs() = x.q.coeffs() + h / 6 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
  y.q.normalize();
  y.p = x.p + h / 6 * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
  y.v = x.v + h / 6 * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
  return y;
}

// Integrates noise-free samples from the first state; returns the max position error.
double IntegrationError(const SplineTrajectory& traj, double* max_rotation_error) {
  ImuSimOptions imu;
  imu.noise = false;
  const std::vector<SimulatedImuSample> samples = SimulateImu(traj, imu);
  const KinematicState s0 = traj.Evaluate(samples.front().t_ns);
  NavState x{s0.T_w_b.rotation().quaternion(), s0.T_w_b.translation(), s0.v_w};
  double max_error = 0.0;
  *max_rotation_error = 0.0;
  for (size_t k = 0; k + 2 < samples.size(); k += 2) {
    x = Rk4Step(x, samples[k], samples[k + 1], samples[k + 2], 2 * 5e-3, imu.gravity_m_s2);
    const KinematicState truth = traj.Evaluate(samples[k + 2].t_ns);
    max_error = std::max(max_error, (x.p - truth.T_w_b.translation()).norm());
    *max_rotation_error = std::max(
        *max_rotation_error, (truth.T_w_b.rotation().inverse() * SO3(x.q)).Log().norm());
  }
  return max_error;
}

TEST(ImuSimulator, NoiseFreeImuIntegratesToGroundTruthProcedural) {
  const SplineTrajectory traj = MakeProceduralFlight({}, kT0, 10.0);
  double rotation_error = 0.0;
  const double position_error = IntegrationError(traj, &rotation_error);
  std::cout << "procedural 10 s: max position error " << position_error << " m, rotation "
            << rotation_error << " rad\n";
  EXPECT_LT(position_error, 1e-3);
  EXPECT_LT(rotation_error, 1e-4);
}

TEST(ImuSimulator, NoiseFreeImuIntegratesToGroundTruthV1_01) {
  DVIO_REQUIRE_DATA(path, "euroc/groundtruth/V1_01_easy.txt");
  const Trajectory gt = ReadTrajectory(path);
  std::vector<PoseSample> poses;
  for (const auto& s : gt.states) poses.push_back({s.t_ns, s.T_w_b});
  // A lively part of V1_01 (40 s after the start).
  const int64_t begin = poses.front().t_ns + 40'000'000'000;
  const SplineTrajectory traj =
      SplineTrajectory::Fit(poses, begin, begin + 10'000'000'000, {}, path);
  double rotation_error = 0.0;
  const double position_error = IntegrationError(traj, &rotation_error);
  std::cout << "V1_01 [40 s, 50 s]: fit rms " << traj.fit_report().position_rms_m << " m / "
            << traj.fit_report().rotation_rms_rad << " rad; IMU integration max position error "
            << position_error << " m, rotation " << rotation_error << " rad\n";
  EXPECT_LT(position_error, 1e-3);
  EXPECT_LT(traj.fit_report().position_rms_m, 3e-3);
  EXPECT_LT(traj.fit_report().rotation_rms_rad, 0.01);
}

TEST(ImuSimulator, NoiseStatisticsFollowTheDensities) {
  const SplineTrajectory traj = MakeProceduralFlight({}, kT0, 60.0);
  ImuSimOptions noisy;
  noisy.seed = 3;
  ImuSimOptions exact = noisy;
  exact.noise = false;
  const auto a = SimulateImu(traj, noisy);
  const auto b = SimulateImu(traj, exact);
  ASSERT_EQ(a.size(), b.size());
  double sum_g = 0.0, sum_a = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    sum_g += (a[k].gyro_rad_s - b[k].gyro_rad_s - a[k].gyro_bias).squaredNorm();
    sum_a += (a[k].accel_m_s2 - b[k].accel_m_s2 - a[k].accel_bias).squaredNorm();
  }
  const double sigma_g = std::sqrt(sum_g / (3.0 * a.size()));
  const double sigma_a = std::sqrt(sum_a / (3.0 * a.size()));
  EXPECT_NEAR(sigma_g, noisy.gyro_noise_density * std::sqrt(200.0), 0.03 * sigma_g);
  EXPECT_NEAR(sigma_a, noisy.accel_noise_density * std::sqrt(200.0), 0.03 * sigma_a);
  // Bias random walk: Var(b(T) - b(0)) = sigma_b^2 T per axis; 3 axes x 2 sensors, loose.
  EXPECT_NE(a.back().gyro_bias, a.front().gyro_bias);
  EXPECT_EQ(a.front().gyro_bias, noisy.initial_gyro_bias);
  // Same seed, same numbers; another seed, others.
  const auto again = SimulateImu(traj, noisy);
  EXPECT_EQ(again[100].accel_m_s2, a[100].accel_m_s2);
  noisy.seed = 4;
  EXPECT_NE(SimulateImu(traj, noisy)[100].accel_m_s2, a[100].accel_m_s2);
}

std::vector<PoseSample> Line(int n, int64_t step_ns) {
  std::vector<PoseSample> poses;
  for (int k = 0; k < n; ++k) {
    poses.push_back({kT0 + k * step_ns, SE3(SO3(), Eigen::Vector3d(0.01 * k, 0, 1))});
  }
  return poses;
}

TEST(SplineTrajectory, BadInputGivesClearErrors) {
  auto message = [](auto&& fn) {
    try {
      fn();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const int64_t step = 5'000'000;
  std::vector<PoseSample> gap = Line(400, step);
  for (size_t k = 200; k < gap.size(); ++k) gap[k].t_ns += 500'000'000;  // 0.5 s hole
  EXPECT_NE(message([&] { SplineTrajectory::Fit(gap, kT0, kT0 + 2'000'000'000, {}, "gap.txt"); })
                .find("gap.txt: gap of 0.505"),
            std::string::npos);
  EXPECT_NE(message([&] { SplineTrajectory::Fit(Line(5, step), kT0, kT0 + 20'000'000, {}, "few.txt"); })
                .find("few.txt: only 5 poses"),
            std::string::npos);
  EXPECT_NE(message([&] {
              SplineTrajectory::Fit(Line(400, step), kT0 - 1'000'000'000, kT0, {}, "early.txt");
            }).find("outside the trajectory"),
            std::string::npos);
  std::vector<PoseSample> backwards = Line(100, step);
  backwards[50].t_ns = backwards[49].t_ns;
  EXPECT_NE(message([&] { SplineTrajectory::Fit(backwards, kT0, kT0 + 100'000'000, {}, "b.txt"); })
                .find("pose 50"),
            std::string::npos);
}

}  // namespace
}  // namespace dvio::synth
