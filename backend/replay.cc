// Simulated-frontend replay and the Monte-Carlo NEES study; see replay.h.
#include "dvio/backend/replay.h"

#include <chrono>
#include <cmath>
#include <iostream>
#include <random>
#include <stdexcept>

#include "dvio/graph/conventions.h"

namespace dvio {
namespace {

Eigen::Matrix<double, 6, 1> Gaussian6(std::mt19937_64& rng,
                                      const Eigen::Matrix<double, 6, 1>& sigmas) {
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 6, 1> d;
  for (int i = 0; i < 6; ++i) d(i) = sigmas(i) * n01(rng);
  return d;
}

Eigen::Vector3d Gaussian3(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n01;
  return Eigen::Vector3d(sigma * n01(rng), sigma * n01(rng), sigma * n01(rng));
}

// Normal quantile (Acklam's rational approximation, |error| < 1.2e-9).
double NormalQuantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - 0.02425) return -NormalQuantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

}  // namespace

double ChiSquareQuantile(double p, double dof) {
  const double z = NormalQuantile(p);
  const double h = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - h + z * std::sqrt(h), 3);
}

ReplayResult RunReplay(const std::vector<ImuSample>& imu, const Trajectory& gt,
                       const ReplayOptions& options,
                       const std::function<void(const ReplayFrame&)>& on_frame) {
  if (!(options.sigma_t_m > 0) || !(options.sigma_r_rad > 0) || !(options.camera_rate_hz > 0)) {
    throw std::invalid_argument("backend replay: sigma_t, sigma_r and camera rate must be > 0");
  }
  const BackendOptions& bo = options.backend;
  // Frames: ground-truth samples inside the IMU span, decimated to the camera rate.
  std::vector<size_t> frames;
  const int64_t period_ns = SecondsToNs(1.0 / options.camera_rate_hz);
  const int64_t t_begin = imu.empty() ? 0 : imu.front().t_ns;
  const int64_t t_end = imu.empty() ? 0 : imu.back().t_ns;
  for (size_t i = 0; i < gt.states.size(); ++i) {
    const int64_t t = gt.states[i].t_ns;
    if (!imu.empty() && (t < t_begin || t > t_end)) continue;  // same frames with --no-imu
    if (!frames.empty() && t - gt.states[frames.back()].t_ns < period_ns * 95 / 100) continue;
    frames.push_back(i);
  }
  if (frames.size() < 3) {
    throw std::invalid_argument(
        "backend replay: fewer than 3 ground-truth frames inside the IMU span");
  }
  auto velocity = [&](size_t i) -> Eigen::Vector3d {
    if (gt.states[i].v_w_b) return *gt.states[i].v_w_b;
    const size_t a = i == 0 ? 0 : i - 1, b = std::min(i + 1, gt.states.size() - 1);
    return (gt.states[b].T_w_b.translation() - gt.states[a].T_w_b.translation()) /
           NsToSeconds(gt.states[b].t_ns - gt.states[a].t_ns);
  };

  std::mt19937_64 rng(options.seed);
  SlidingWindowBackend backend(bo,
                               [](const std::string& m) { std::cerr << "backend: " << m << "\n"; });
  const TrajectoryState& g0 = gt.states[frames[0]];
  SE3 T0 = g0.T_w_b;
  Eigen::Vector3d v0 = velocity(frames[0]);
  ImuBias b0;
  if (options.init_bias_from_gt && g0.gyro_bias_rad_s && g0.accel_bias_m_s2) {
    b0 = ImuBias(*g0.gyro_bias_rad_s, *g0.accel_bias_m_s2);
  }
  if (options.perturb_initial_state) {
    Eigen::Matrix<double, 6, 1> ps;
    ps << Eigen::Vector3d::Constant(bo.prior_rotation_sigma_rad),
        Eigen::Vector3d::Constant(bo.prior_position_sigma_m);
    T0 = T0.Retract(Gaussian6(rng, ps));
    if (bo.use_imu) {
      v0 += Gaussian3(rng, bo.prior_velocity_sigma_m_s);
      Eigen::Matrix<double, 6, 1> bs;
      bs << Eigen::Vector3d::Constant(bo.prior_gyro_bias_sigma),
          Eigen::Vector3d::Constant(bo.prior_accel_bias_sigma);
      b0 = b0.Retract(Gaussian6(rng, bs));
    }
  }
  backend.Initialize(g0.t_ns, T0, v0, b0);
  ReplayResult result;
  auto emit = [&](size_t gt_index, double us) {
    ReplayFrame f;
    f.estimate = backend.Newest();
    f.gt = gt.states[gt_index];
    if (!f.gt.v_w_b) f.gt.v_w_b = velocity(gt_index);
    f.update_us = us;
    result.frames.push_back(f);
    if (on_frame) on_frame(f);
  };
  emit(frames[0], 0.0);
  Eigen::Matrix<double, 6, 1> sigmas;
  sigmas << Eigen::Vector3d::Constant(options.sigma_r_rad),
      Eigen::Vector3d::Constant(options.sigma_t_m);
  Matrix6d information = Matrix6d::Zero();
  information.diagonal() = sigmas.cwiseInverse().cwiseAbs2();
  for (size_t f = 1; f < frames.size(); ++f) {
    const TrajectoryState& g = gt.states[frames[f]];
    const uint64_t ref = backend.reference_keyframe_id();  // frame id == index into `frames`
    const SE3& T_w_b_ref = gt.states[frames[ref]].T_w_b;
    const SE3 T_ref_cur_gt = (T_w_b_ref * bo.T_b_c).inverse() * (g.T_w_b * bo.T_b_c);
    RelativePoseMeasurement m;
    m.ref_frame_id = ref;
    m.T_ref_cur = T_ref_cur_gt.Retract(Gaussian6(rng, sigmas));
    m.information = information;
    UpdateReport report;
    const auto start = std::chrono::steady_clock::now();
    backend.AddFrame(g.t_ns, imu, m, &report);
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    if (report.marginalized) {
      (report.front_marginalization ? result.front_marginalizations
                                    : result.back_marginalizations)++;
    }
    result.warnings += static_cast<int>(report.warnings.size());
    emit(frames[f], us);
  }
  result.final_covariance = backend.NewestCovariance();
  if (bo.batch) result.batch = backend.SolveBatch(&result.batch_report);
  return result;
}

SyntheticScenario MakeSyntheticScenario(double duration_s, const ImuParams& params, uint64_t seed) {
  const double rate = 200.0, dt = 1.0 / rate;
  const int n = static_cast<int>(duration_s * rate) + 1;
  const Eigen::Vector3d amp(2.0, 1.5, 0.5), w(0.5, 0.7, 0.9), ph(0.0, 0.3, 1.0);
  auto position = [&](double t) {
    return Eigen::Vector3d(amp(0) * std::sin(w(0) * t + ph(0)), amp(1) * std::sin(w(1) * t + ph(1)),
                           1.0 + amp(2) * std::sin(w(2) * t + ph(2)));
  };
  auto velocity = [&](double t) {
    return Eigen::Vector3d(amp(0) * w(0) * std::cos(w(0) * t + ph(0)),
                           amp(1) * w(1) * std::cos(w(1) * t + ph(1)),
                           amp(2) * w(2) * std::cos(w(2) * t + ph(2)));
  };
  auto acceleration = [&](double t) {
    return Eigen::Vector3d(-amp(0) * w(0) * w(0) * std::sin(w(0) * t + ph(0)),
                           -amp(1) * w(1) * w(1) * std::sin(w(1) * t + ph(1)),
                           -amp(2) * w(2) * w(2) * std::sin(w(2) * t + ph(2)));
  };
  auto rotation = [&](double t) {
    return SO3::Exp(Eigen::Vector3d(0, 0, 0.8 * std::sin(0.4 * t))) *
           SO3::Exp(Eigen::Vector3d(0, 0.2 * std::sin(0.6 * t), 0)) *
           SO3::Exp(Eigen::Vector3d(0.2 * std::sin(0.5 * t + 1.0), 0, 0));
  };
  std::mt19937_64 rng(seed * 7919 + 17);
  SyntheticScenario sc;
  sc.gt.format = TrajectoryFormat::kAslGroundTruth;
  Eigen::Vector3d bg(0.003, -0.002, 0.004), ba(0.05, -0.03, 0.04);
  const double sg = params.gyro_noise_density * std::sqrt(rate);
  const double sa = params.accel_noise_density * std::sqrt(rate);
  const double sbg = params.gyro_random_walk * std::sqrt(dt);
  const double sba = params.accel_random_walk * std::sqrt(dt);
  const int64_t t0_ns = 1'000'000'000;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const double h = 1e-4;
    const SO3 R = rotation(t);
    const Eigen::Vector3d omega_b = (rotation(t - h).inverse() * rotation(t + h)).Log() / (2 * h);
    ImuSample s;
    s.t_ns = t0_ns + SecondsToNs(t);
    s.gyro_rad_s = omega_b + bg + Gaussian3(rng, sg);
    s.accel_m_s2 = R.inverse() * (acceleration(t) - params.gravity_w) + ba + Gaussian3(rng, sa);
    sc.imu.push_back(s);
    TrajectoryState g;
    g.t_ns = s.t_ns;
    g.T_w_b = SE3(R, position(t));
    g.v_w_b = velocity(t);
    g.gyro_bias_rad_s = bg;
    g.accel_bias_m_s2 = ba;
    sc.gt.states.push_back(g);
    bg += Gaussian3(rng, sbg);
    ba += Gaussian3(rng, sba);
  }
  return sc;
}

double StateNees(const BackendState& est, const TrajectoryState& truth,
                 const Eigen::MatrixXd& cov) {
  Eigen::VectorXd e(cov.rows());
  e.head<6>() = est.T_w_b.Local(truth.T_w_b);
  if (cov.rows() == 15) {
    e.segment<3>(6) = truth.v_w_b.value_or(Eigen::Vector3d::Zero()) - est.v_w;
    e.segment<3>(9) = truth.gyro_bias_rad_s.value_or(Eigen::Vector3d::Zero()) - est.bias.gyro;
    e.segment<3>(12) = truth.accel_bias_m_s2.value_or(Eigen::Vector3d::Zero()) - est.bias.accel;
  } else if (cov.rows() != 6) {
    throw std::invalid_argument("StateNees: covariance must be 6x6 or 15x15");
  }
  return e.dot(cov.ldlt().solve(e));
}

NeesStudy RunNeesStudy(int runs, double duration_s, const ReplayOptions& options, uint64_t seed0) {
  NeesStudy study;
  study.runs = runs;
  double pos_err = 0.0;
  for (int r = 0; r < runs; ++r) {
    const SyntheticScenario sc = MakeSyntheticScenario(duration_s, options.backend.imu, seed0 + r);
    ReplayOptions o = options;
    o.seed = seed0 + r;
    o.perturb_initial_state = true;
    o.init_bias_from_gt = true;
    const ReplayResult res = RunReplay(sc.imu, sc.gt, o);
    const ReplayFrame& last = res.frames.back();
    study.dim = static_cast<int>(res.final_covariance.rows());
    study.nees.push_back(StateNees(last.estimate, last.gt, res.final_covariance));
    const Eigen::Matrix<double, 6, 1> e = last.estimate.T_w_b.Local(last.gt.T_w_b);
    const Eigen::MatrixXd P = res.final_covariance.topLeftCorner(6, 6);
    study.mean_nees_pose += e.dot(P.ldlt().solve(e)) / runs;
    const Eigen::Vector3d ep = e.tail<3>();
    study.mean_nees_position += ep.dot(P.bottomRightCorner(3, 3).ldlt().solve(ep)) / runs;
    pos_err += (last.estimate.T_w_b.translation() - last.gt.T_w_b.translation()).norm();
  }
  double sum = 0.0;
  int inside = 0;
  study.run_lower95 = ChiSquareQuantile(0.025, study.dim);
  study.run_upper95 = ChiSquareQuantile(0.975, study.dim);
  for (double v : study.nees) {
    sum += v;
    if (v >= study.run_lower95 && v <= study.run_upper95) ++inside;
  }
  study.mean_nees = sum / runs;
  study.lower95 = ChiSquareQuantile(0.025, static_cast<double>(runs) * study.dim) / runs;
  study.upper95 = ChiSquareQuantile(0.975, static_cast<double>(runs) * study.dim) / runs;
  study.fraction_runs_inside = static_cast<double>(inside) / runs;
  study.position_lower95 = ChiSquareQuantile(0.025, 3.0 * runs) / runs;
  study.position_upper95 = ChiSquareQuantile(0.975, 3.0 * runs) / runs;
  study.pose_lower95 = ChiSquareQuantile(0.025, 6.0 * runs) / runs;
  study.pose_upper95 = ChiSquareQuantile(0.975, 6.0 * runs) / runs;
  study.mean_position_error_m = pos_err / runs;
  return study;
}

}  // namespace dvio
