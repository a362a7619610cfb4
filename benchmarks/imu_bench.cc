// IMU preintegration and ImuFactor cost (Forster et al. T-RO 2017): nanoseconds per IMU
// sample for preintegration with covariance (eq. 63) and bias Jacobians (appendix B),
// Euler and midpoint; ImuFactor::Evaluate with all five Jacobian blocks against a Ceres
// autodiff version of the same residual (eq. 45, same retraction) in the same run.
//
//   build-*/bin/imu_bench [--benchmark_filter=...]
// Counters: ns_per_sample (preintegration, per IMU sample; windows of 0.05-1 s at 200 Hz),
// ns_per_eval (factor), shown with an SI prefix ("77.6ns"). Target: <= 100 ns/sample.
// Measured: --benchmark_repetitions=5 --benchmark_min_time=0.5 (median CPU time).
#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dvio/factors/imu_factor.h"
#include "dvio/factors/imu_preintegration.h"

namespace dvio {
namespace {

// Deterministic, smoothly varying synthetic samples at 200 Hz (a figure-eight-like motion).
std::vector<ImuSample> Samples(int n) {
  std::vector<ImuSample> out(n);
  for (int k = 0; k < n; ++k) {
    const double t = 0.005 * k;
    out[k].t_ns = 5'000'000LL * k;
    out[k].gyro_rad_s = Eigen::Vector3d(0.3 * std::sin(1.3 * t), 0.2 * std::cos(0.7 * t), 0.4 + 0.25 * std::cos(0.5 * t));
    out[k].accel_m_s2 = Eigen::Vector3d(1.2 * std::sin(0.8 * t), 2.5 * std::sin(1.6 * t), 9.81 + 0.2 * std::cos(0.8 * t));
  }
  return out;
}

const ImuBias kBias(Eigen::Vector3d(0.01, -0.02, 0.015), Eigen::Vector3d(0.1, -0.05, 0.2));
constexpr int kWindow = 200;  // 1 s at 200 Hz (dense baseline and factor setup)

// Per IMU sample (= per integration step): CPU time / steps, shown in ns (the counter
// value itself is in seconds, as Google Benchmark's inverted rates are).
benchmark::Counter PerSample(const benchmark::State& state, int steps) {
  return benchmark::Counter(static_cast<double>(state.iterations()) * steps,
                            benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

std::string WindowLabel(ImuIntegrationScheme scheme, int steps) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%s, %.2f s window", ImuIntegrationSchemeName(scheme), steps / 200.0);
  return buf;
}

// Integrate() over a window of range(1) steps at 200 Hz between frame times that are not
// sample times (both end intervals interpolated), then covariance() and d_R_d_bg(): the
// whole cost of one window including covariance and bias Jacobians, per sample.
void BM_Preintegrate(benchmark::State& state) {
  ImuParams params;
  params.scheme = state.range(0) == 0 ? ImuIntegrationScheme::kEuler : ImuIntegrationScheme::kMidpoint;
  const int steps = static_cast<int>(state.range(1));
  const auto samples = Samples(steps + 1);
  for (auto _ : state) {
    ImuPreintegration pim = ImuPreintegration::Integrate(params, kBias, samples, samples.front().t_ns + 1'000'000,
                                                         samples.back().t_ns - 1'000'000);
    const ImuPreintegration::Matrix9 cov = pim.covariance();
    const Eigen::Matrix3d J = pim.d_R_d_bg();
    benchmark::DoNotOptimize(cov.data());
    benchmark::DoNotOptimize(J.data());
    benchmark::DoNotOptimize(pim.d_p_d_bg().data());
  }
  state.counters["ns_per_sample"] = PerSample(state, steps);
  state.SetLabel(WindowLabel(params.scheme, steps));
}
BENCHMARK(BM_Preintegrate)->ArgsProduct({{0, 1}, {200, 100, 20, 10}});

// AddMeasurement() sample by sample (the frontend's streaming use), 1 s window.
void BM_PreintegrateStreaming(benchmark::State& state) {
  ImuParams params;
  params.scheme = state.range(0) == 0 ? ImuIntegrationScheme::kEuler : ImuIntegrationScheme::kMidpoint;
  const auto samples = Samples(kWindow + 1);
  for (auto _ : state) {
    ImuPreintegration pim(params, kBias);
    for (const auto& s : samples) pim.AddMeasurement(s);
    const ImuPreintegration::Matrix9 cov = pim.covariance();
    benchmark::DoNotOptimize(cov.data());
  }
  state.counters["ns_per_sample"] = PerSample(state, kWindow);
  state.SetLabel(WindowLabel(params.scheme, kWindow));
}
BENCHMARK(BM_PreintegrateStreaming)->Arg(0)->Arg(1);

// Baseline: Forster eq. 62-63 and appendix B written the textbook way, dense 9x9 A and
// 9x3 B matrices, Euler, sample-aligned interval (what the block-wise Step replaces).
struct DenseResult {
  Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix3d dR = Eigen::Matrix3d::Identity();
  Eigen::Vector3d dv = Eigen::Vector3d::Zero(), dp = Eigen::Vector3d::Zero();
  Eigen::Matrix3d dR_dbg = Eigen::Matrix3d::Zero(), dv_dbg = Eigen::Matrix3d::Zero(),
                  dv_dba = Eigen::Matrix3d::Zero(), dp_dbg = Eigen::Matrix3d::Zero(),
                  dp_dba = Eigen::Matrix3d::Zero();
};

DenseResult DenseReference(const ImuParams& params, const ImuBias& bias, const std::vector<ImuSample>& samples) {
  DenseResult r;
  for (size_t k = 0; k + 1 < samples.size(); ++k) {
    const double dt = 1e-9 * static_cast<double>(samples[k + 1].t_ns - samples[k].t_ns);
    const Eigen::Vector3d w = samples[k].gyro_rad_s - bias.gyro, a = samples[k].accel_m_s2 - bias.accel;
    Eigen::Matrix3d dR_inc, Jr;
    ExpAndRightJacobian(w * dt, &dR_inc, &Jr);
    const Eigen::Matrix3d ax = SO3::Hat(a);
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
    A.block<3, 3>(0, 0) = dR_inc.transpose();
    A.block<3, 3>(3, 0) = -r.dR * ax * dt;
    A.block<3, 3>(6, 0) = -0.5 * r.dR * ax * dt * dt;
    A.block<3, 3>(6, 3) = Eigen::Matrix3d::Identity() * dt;
    Eigen::Matrix<double, 9, 3> Bg = Eigen::Matrix<double, 9, 3>::Zero(), Ba = Eigen::Matrix<double, 9, 3>::Zero();
    Bg.block<3, 3>(0, 0) = Jr * dt;
    Ba.block<3, 3>(3, 0) = r.dR * dt;
    Ba.block<3, 3>(6, 0) = 0.5 * r.dR * dt * dt;
    const double sg2 = std::pow(params.GyroSigma(dt), 2), sa2 = std::pow(params.AccelSigma(dt), 2);
    r.cov = A * r.cov * A.transpose() + sg2 * Bg * Bg.transpose() + sa2 * Ba * Ba.transpose();
    r.dp_dba += r.dv_dba * dt - 0.5 * r.dR * dt * dt;
    r.dp_dbg += r.dv_dbg * dt - 0.5 * r.dR * ax * r.dR_dbg * dt * dt;
    r.dv_dba -= r.dR * dt;
    r.dv_dbg -= r.dR * ax * r.dR_dbg * dt;
    r.dR_dbg = dR_inc.transpose() * r.dR_dbg - Jr * dt;
    r.dp += r.dv * dt + 0.5 * r.dR * a * dt * dt;
    r.dv += r.dR * a * dt;
    r.dR = r.dR * dR_inc;
  }
  return r;
}

void BM_PreintegrateDenseReference(benchmark::State& state) {
  ImuParams params;
  const auto samples = Samples(kWindow + 1);
  for (auto _ : state) {
    const DenseResult r = DenseReference(params, kBias, samples);
    benchmark::DoNotOptimize(r.cov.data());
    benchmark::DoNotOptimize(r.dp_dbg.data());
  }
  state.counters["ns_per_sample"] = PerSample(state, kWindow);
  state.SetLabel("euler, 1.00 s window, dense 9x9 baseline");
}
BENCHMARK(BM_PreintegrateDenseReference);

// ---- the factor, analytic vs Ceres autodiff ----

struct FactorSetup {
  ImuPreintegration pim;
  SE3 T_i, T_j;
  Eigen::Vector3d v_i, v_j;
  ImuBias b_i;
};

FactorSetup MakeSetup() {
  ImuParams params;
  const auto samples = Samples(kWindow + 1);
  FactorSetup s{ImuPreintegration::Integrate(params, kBias, samples, 0, samples.back().t_ns), {}, {}, {}, {}, {}};
  s.T_i = SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  s.v_i = Eigen::Vector3d(0.5, -0.2, 0.1);
  const NavState j = s.pim.Predict({s.T_i.rotation(), s.T_i.translation(), s.v_i}, kBias);
  s.T_j = SE3(j.R_w_b * SO3::Exp(Eigen::Vector3d(0.02, 0.01, -0.03)), j.p_w_b + Eigen::Vector3d(0.1, 0.0, -0.05));
  s.v_j = j.v_w_b + Eigen::Vector3d(0.05, 0.02, 0.0);
  s.b_i = ImuBias(kBias.gyro + Eigen::Vector3d::Constant(1e-3), kBias.accel + Eigen::Vector3d::Constant(0.02));
  return s;
}

// Eq. 45 as a templated functor of the tangent increments (dvio's retraction), so that
// Ceres' autodiff Jacobians are the same tangent Jacobians as ImuFactor's.
struct ImuResidualFunctor {
  const FactorSetup* s;
  template <typename T>
  bool operator()(const T* d_pose_i, const T* d_v_i, const T* d_pose_j, const T* d_v_j, const T* d_b,
                  T* residual) const {
    using M3 = Eigen::Matrix<T, 3, 3>;
    using V3 = Eigen::Matrix<T, 3, 1>;
    const ImuPreintegration& pim = s->pim;
    auto exp = [](const V3& phi) {
      M3 R;
      ceres::AngleAxisToRotationMatrix(phi.data(), ceres::ColumnMajorAdapter3x3(R.data()));
      return R;
    };
    const M3 Ri0 = s->T_i.rotation().matrix().cast<T>(), Rj0 = s->T_j.rotation().matrix().cast<T>();
    const M3 R_i = Ri0 * exp(V3(d_pose_i[0], d_pose_i[1], d_pose_i[2]));
    const M3 R_j = Rj0 * exp(V3(d_pose_j[0], d_pose_j[1], d_pose_j[2]));
    const V3 p_i = s->T_i.translation().cast<T>() + Ri0 * V3(d_pose_i[3], d_pose_i[4], d_pose_i[5]);
    const V3 p_j = s->T_j.translation().cast<T>() + Rj0 * V3(d_pose_j[3], d_pose_j[4], d_pose_j[5]);
    const V3 v_i = s->v_i.cast<T>() + V3(d_v_i[0], d_v_i[1], d_v_i[2]);
    const V3 v_j = s->v_j.cast<T>() + V3(d_v_j[0], d_v_j[1], d_v_j[2]);
    const V3 dbg = (s->b_i.gyro - pim.bias_lin().gyro).cast<T>() + V3(d_b[0], d_b[1], d_b[2]);
    const V3 dba = (s->b_i.accel - pim.bias_lin().accel).cast<T>() + V3(d_b[3], d_b[4], d_b[5]);
    const M3 dR_c = pim.delta_R_matrix().cast<T>() * exp(pim.d_R_d_bg().cast<T>() * dbg);
    const V3 dv_c = pim.delta_v().cast<T>() + pim.d_v_d_bg().cast<T>() * dbg + pim.d_v_d_ba().cast<T>() * dba;
    const V3 dp_c = pim.delta_p().cast<T>() + pim.d_p_d_bg().cast<T>() * dbg + pim.d_p_d_ba().cast<T>() * dba;
    const M3 E = dR_c.transpose() * R_i.transpose() * R_j;
    T r_R[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(E.data()), r_R);
    const T dt(pim.dt());
    const V3 g = pim.params().gravity_w.cast<T>();
    const V3 r_v = R_i.transpose() * (v_j - v_i - g * dt) - dv_c;
    const V3 r_p = R_i.transpose() * (p_j - p_i - v_i * dt - T(0.5) * g * dt * dt) - dp_c;
    for (int k = 0; k < 3; ++k) {
      residual[k] = r_R[k];
      residual[3 + k] = r_v[k];
      residual[6 + k] = r_p[k];
    }
    return true;
  }
};

using CeresImuCost = ceres::AutoDiffCostFunction<ImuResidualFunctor, 9, 6, 3, 6, 3, 6>;

void BM_ImuFactorAnalytic(benchmark::State& state) {
  const FactorSetup s = MakeSetup();
  const ImuFactor f(X(0), V(0), X(1), V(1), B(0), s.pim);
  ImuFactor::Jacobian<SE3> J_pi, J_pj;
  ImuFactor::Jacobian<Eigen::Vector3d> J_vi, J_vj;
  ImuFactor::Jacobian<ImuBias> J_b;
  for (auto _ : state) {
    auto r = f.Evaluate(s.T_i, s.v_i, s.T_j, s.v_j, s.b_i, &J_pi, &J_vi, &J_pj, &J_vj, &J_b);
    benchmark::DoNotOptimize(r.data());
    benchmark::DoNotOptimize(J_b.data());
  }
  state.counters["ns_per_eval"] = PerSample(state, 1);
}
BENCHMARK(BM_ImuFactorAnalytic);

void BM_ImuFactorCeresAutodiff(benchmark::State& state) {
  const FactorSetup s = MakeSetup();
  CeresImuCost cost(new ImuResidualFunctor{&s});
  double zeros[6] = {0, 0, 0, 0, 0, 0};
  const double* params[5] = {zeros, zeros, zeros, zeros, zeros};
  double residual[9];
  double J[5][9 * 6];
  double* jacobians[5] = {J[0], J[1], J[2], J[3], J[4]};
  for (auto _ : state) {
    cost.Evaluate(params, residual, jacobians);
    benchmark::DoNotOptimize(residual);
    benchmark::DoNotOptimize(J[4]);
  }
  state.counters["ns_per_eval"] = PerSample(state, 1);
}
BENCHMARK(BM_ImuFactorCeresAutodiff);

// Before timing: the implementations compared must agree (else the comparison is meaningless).
void CheckAgreement() {
  {
    ImuParams params;
    params.scheme = ImuIntegrationScheme::kEuler;
    const auto samples = Samples(kWindow + 1);
    const DenseResult d = DenseReference(params, kBias, samples);
    const ImuPreintegration p =
        ImuPreintegration::Integrate(params, kBias, samples, samples.front().t_ns, samples.back().t_ns);
    const double e_cov = (p.covariance() - d.cov).norm() / d.cov.norm();
    const double e_J = std::max({(p.d_R_d_bg() - d.dR_dbg).norm(), (p.d_v_d_bg() - d.dv_dbg).norm(),
                                 (p.d_p_d_bg() - d.dp_dbg).norm(), (p.d_p_d_ba() - d.dp_dba).norm()});
    std::printf("block-wise vs dense preintegration: covariance rel. diff %.3e, bias Jacobians abs diff %.3e\n",
                e_cov, e_J);
    if (!(e_cov < 1e-10 && e_J < 1e-10)) {
      std::fprintf(stderr, "error: block-wise and dense preintegration disagree\n");
      std::exit(1);
    }
  }
  const FactorSetup s = MakeSetup();
  const ImuFactor f(X(0), V(0), X(1), V(1), B(0), s.pim);
  ImuFactor::Jacobian<SE3> J_pi, J_pj;
  ImuFactor::Jacobian<Eigen::Vector3d> J_vi, J_vj;
  ImuFactor::Jacobian<ImuBias> J_b;
  const auto r = f.Evaluate(s.T_i, s.v_i, s.T_j, s.v_j, s.b_i, &J_pi, &J_vi, &J_pj, &J_vj, &J_b);
  CeresImuCost cost(new ImuResidualFunctor{&s});
  double zeros[6] = {0, 0, 0, 0, 0, 0};
  const double* params[5] = {zeros, zeros, zeros, zeros, zeros};
  double residual[9];
  // Ceres: row-major 9 x n blocks.
  Eigen::Matrix<double, 9, 6, Eigen::RowMajor> C_pi, C_pj, C_b;
  Eigen::Matrix<double, 9, 3, Eigen::RowMajor> C_vi, C_vj;
  double* jacobians[5] = {C_pi.data(), C_vi.data(), C_pj.data(), C_vj.data(), C_b.data()};
  cost.Evaluate(params, residual, jacobians);
  double worst = (Eigen::Map<Eigen::Matrix<double, 9, 1>>(residual) - r).cwiseAbs().maxCoeff();
  worst = std::max({worst, (C_pi - J_pi).cwiseAbs().maxCoeff(), (C_pj - J_pj).cwiseAbs().maxCoeff(),
                    (C_vi - J_vi).cwiseAbs().maxCoeff(), (C_vj - J_vj).cwiseAbs().maxCoeff(),
                    (C_b - J_b).cwiseAbs().maxCoeff()});
  std::printf("analytic vs Ceres autodiff: max |difference| over residual and all Jacobians = %.3e\n", worst);
  if (!(worst < 1e-9)) {
    std::fprintf(stderr, "error: analytic and autodiff ImuFactor disagree\n");
    std::exit(1);
  }
}

}  // namespace
}  // namespace dvio

int main(int argc, char** argv) {
  dvio::CheckAgreement();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
