// Visual-inertial initialization (see vi_initializer.h).
#include "dvio/vio/vi_initializer.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "dvio/factors/imu_preintegration.h"

namespace dvio {
namespace {

double Seconds(int64_t ns) { return 1e-9 * static_cast<double>(ns); }

struct Pair {
  size_t i = 0, j = 0;  // frame indices
  double dt = 0.0;
  ImuPreintegration pim;
};

}  // namespace

void ValidateViInitOptions(const ViInitOptions& o) {
  const double positive[] = {o.static_window_s,  o.static_accel_std,       o.static_gyro_std,
                             o.static_mean_accel_change, o.static_mean_gyro_change,
                             o.static_gravity_tolerance, o.min_window_s,  o.retry_interval_s,
                             o.pair_interval_s,  o.max_gravity_norm_error, o.max_scale_rel_sigma, o.max_condition_number,
                             o.relaxed_scale_rel_sigma};
  for (double v : positive) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw std::invalid_argument("ViInitOptions: windows, thresholds and sigmas must be finite and > 0");
    }
  }
  if (!(o.relax_after_s >= 0)) throw std::invalid_argument("ViInitOptions: relax_after_s must be >= 0");
  if (!(o.static_min_duration_s >= 0)) throw std::invalid_argument("ViInitOptions: static_min_duration_s must be >= 0");
  if (!(o.max_window_s >= o.min_window_s)) {
    throw std::invalid_argument("ViInitOptions: max_window_s must be >= min_window_s");
  }
}

StaticStart DetectStaticStart(const std::vector<ImuSample>& imu, const ImuParams& params,
                              const ViInitOptions& options) {
  StaticStart out;
  if (imu.size() < 2) {
    out.message = "no IMU samples";
    return out;
  }
  const double g = params.gravity_w.norm();
  const int64_t window_ns = static_cast<int64_t>(options.static_window_s * 1e9);
  size_t begin = 0;
  Eigen::Vector3d sum_a = Eigen::Vector3d::Zero(), sum_w = Eigen::Vector3d::Zero();
  size_t n_total = 0;
  size_t end = 0;  // samples [0, end) are static
  std::string why;
  while (begin < imu.size()) {
    size_t stop = begin;
    while (stop < imu.size() && imu[stop].t_ns - imu[begin].t_ns < window_ns) ++stop;
    if (stop == imu.size() && imu.back().t_ns - imu[begin].t_ns < window_ns) break;  // partial last window
    const double n = static_cast<double>(stop - begin);
    Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mw = Eigen::Vector3d::Zero();
    for (size_t k = begin; k < stop; ++k) {
      ma += imu[k].accel_m_s2;
      mw += imu[k].gyro_rad_s;
    }
    ma /= n;
    mw /= n;
    double va = 0.0, vw = 0.0;
    for (size_t k = begin; k < stop; ++k) {
      va += (imu[k].accel_m_s2 - ma).squaredNorm();
      vw += (imu[k].gyro_rad_s - mw).squaredNorm();
    }
    const double sa = std::sqrt(va / n), sw = std::sqrt(vw / n);
    std::ostringstream reason;
    if (sa > options.static_accel_std) {
      reason << "accel spread " << sa << " m/s^2 > " << options.static_accel_std;
    } else if (sw > options.static_gyro_std) {
      reason << "gyro spread " << sw << " rad/s > " << options.static_gyro_std;
    } else if (std::abs(ma.norm() - g) > options.static_gravity_tolerance) {
      reason << "|accel| " << ma.norm() << " m/s^2 is not |g| " << g;
    } else if (n_total > 0 && (ma - sum_a / static_cast<double>(n_total)).norm() > options.static_mean_accel_change) {
      reason << "mean accel moved " << (ma - sum_a / static_cast<double>(n_total)).norm() << " m/s^2 > "
             << options.static_mean_accel_change;
    } else if (n_total > 0 && (mw - sum_w / static_cast<double>(n_total)).norm() > options.static_mean_gyro_change) {
      reason << "mean gyro moved " << (mw - sum_w / static_cast<double>(n_total)).norm() << " rad/s > "
             << options.static_mean_gyro_change;
    }
    if (!reason.str().empty()) {
      why = reason.str();
      break;
    }
    out.accel_std = std::max(out.accel_std, sa);
    out.gyro_std = std::max(out.gyro_std, sw);
    for (size_t k = begin; k < stop; ++k) {
      sum_a += imu[k].accel_m_s2;
      sum_w += imu[k].gyro_rad_s;
    }
    n_total += stop - begin;
    end = stop;
    begin = stop;
  }
  const double duration = end > 0 ? Seconds(imu[end - 1].t_ns - imu[0].t_ns) : 0.0;
  std::ostringstream msg;
  if (end == 0 || duration < options.static_min_duration_s) {
    msg << "no static start (" << duration << " s at rest < " << options.static_min_duration_s << " s"
        << (why.empty() ? "" : "; then " + why) << ")";
    out.message = msg.str();
    return out;
  }
  out.detected = true;
  out.t_begin_ns = imu[0].t_ns;
  out.t_end_ns = imu[end - 1].t_ns;
  const Eigen::Vector3d mean_a = sum_a / static_cast<double>(n_total);
  out.gravity_b = -g * mean_a.normalized();
  out.gyro_bias = sum_w / static_cast<double>(n_total);
  msg << "static start " << duration << " s (accel spread <= " << out.accel_std << " m/s^2, gyro spread <= "
      << out.gyro_std << " rad/s" << (why.empty() ? "" : "; ended: " + why) << ")";
  out.message = msg.str();
  return out;
}

AlignmentResult AlignVisualInertial(const std::vector<AlignmentFrame>& frames, const std::vector<ImuSample>& imu,
                                    const SE3& T_b_c, const ImuParams& params, const ViInitOptions& options,
                                    const Eigen::Vector3d& initial_gyro_bias) {
  AlignmentResult out;
  if (frames.size() < 3) {
    out.message = "fewer than 3 frames";
    return out;
  }
  // Frames used: the last (where the backend starts), then back in time each one at least
  // pair_interval_s before the last used.
  std::vector<size_t> used{frames.size() - 1};
  for (size_t k = frames.size() - 1; k-- > 0;) {
    if (Seconds(frames[used.back()].t_ns - frames[k].t_ns) >= options.pair_interval_s - 1e-6) used.push_back(k);
  }
  std::reverse(used.begin(), used.end());
  if (used.size() < 4) {
    out.message = "fewer than 4 frames " + std::to_string(options.pair_interval_s) + " s apart";
    return out;
  }
  const SE3 T_c_b = T_b_c.inverse();
  const Eigen::Vector3d p_cb = T_c_b.translation();  // body origin in the camera [m]
  const SO3 R_cb = T_c_b.rotation();
  auto R_wb = [&](size_t k) { return frames[k].T_wf_c.rotation() * R_cb; };

  ImuBias bias(initial_gyro_bias, Eigen::Vector3d::Zero());
  std::vector<Pair> pairs;
  try {
    for (size_t u = 0; u + 1 < used.size(); ++u) {
      const size_t i = used[u], j = used[u + 1];
      pairs.push_back({i, j, Seconds(frames[j].t_ns - frames[i].t_ns),
                       ImuPreintegration::Integrate(params, bias, imu, frames[i].t_ns, frames[j].t_ns,
                                                    "IMU stream")});
    }
  } catch (const std::exception& e) {
    out.message = std::string("IMU does not cover the frames: ") + e.what();
    return out;
  }
  out.pairs = static_cast<int>(pairs.size());

  // 1. Gyro bias.
  for (int it = 0; it < 3; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (const Pair& p : pairs) {
      const SO3 R_ij = R_wb(p.i).inverse() * R_wb(p.j);
      const Eigen::Vector3d r = (p.pim.CorrectedDeltaR(bias).inverse() * R_ij).Log();
      const Eigen::Matrix3d J = p.pim.d_R_d_bg();
      H += J.transpose() * J;
      b += J.transpose() * r;
    }
    const Eigen::Vector3d d = H.ldlt().solve(b);
    if (!d.allFinite()) {
      out.message = "gyro bias not determined";
      return out;
    }
    bias.gyro += d;
  }
  for (Pair& p : pairs) p.pim.Reintegrate(bias);

  // 2./3. Scale, gravity, velocities (+ accel bias). Unknowns: v (3 per used frame), then
  // gravity (3 free, or 2 tangent), scale, [accel bias 3].
  const int nv = 3 * static_cast<int>(used.size());
  const double G = params.gravity_w.norm();
  Eigen::Vector3d g_est = Eigen::Vector3d::Zero();
  double s_est = 0.0;
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> v_est(used.size(), Eigen::Vector3d::Zero());
  constexpr int kStages = 5;  // free gravity, then 4 tangent refinements
  for (int stage = 0; stage < kStages; ++stage) {
    const bool free_g = stage == 0;
    const bool with_ba = !free_g && options.estimate_accel_bias;
    const int ng = free_g ? 3 : 2;
    const int n = nv + ng + 1 + (with_ba ? 3 : 0);
    const int m = 6 * static_cast<int>(pairs.size());
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, n);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(m);
    Eigen::Matrix<double, 3, 2> B = Eigen::Matrix<double, 3, 2>::Zero();
    Eigen::Vector3d g0 = Eigen::Vector3d::Zero();
    if (!free_g) {
      g0 = G * g_est.normalized();
      Eigen::Vector3d a = g0.normalized().cross(Eigen::Vector3d::UnitX());
      if (a.norm() < 0.1) a = g0.normalized().cross(Eigen::Vector3d::UnitY());
      a.normalize();
      B.col(0) = a;
      B.col(1) = g0.normalized().cross(a);
    }
    for (size_t k = 0; k < pairs.size(); ++k) {
      const Pair& p = pairs[k];
      const int r = 6 * static_cast<int>(k);
      const int vi = 3 * static_cast<int>(k), vj = vi + 3;  // used frames k and k+1
      const double dt = p.dt;
      const Eigen::Matrix3d Rbi = R_wb(p.i).matrix();
      const Eigen::Vector3d dpc = frames[p.j].T_wf_c.translation() - frames[p.i].T_wf_c.translation();
      const Eigen::Vector3d lever =
          frames[p.j].T_wf_c.rotation() * p_cb - frames[p.i].T_wf_c.rotation() * p_cb;
      const ImuBias b_lin(bias.gyro, Eigen::Vector3d::Zero());
      // position rows: s dpc - v_i dt - g dt^2/2 [- Rbi Jp_ba ba] = Rbi dp - lever
      A.block<3, 3>(r, vi) = -dt * Eigen::Matrix3d::Identity();
      A.block<3, 1>(r, nv + ng) = dpc;
      y.segment<3>(r) = Rbi * p.pim.CorrectedDeltaP(b_lin) - lever;
      // velocity rows: v_j - v_i - g dt [- Rbi Jv_ba ba] = Rbi dv
      A.block<3, 3>(r + 3, vi) = -Eigen::Matrix3d::Identity();
      A.block<3, 3>(r + 3, vj) = Eigen::Matrix3d::Identity();
      y.segment<3>(r + 3) = Rbi * p.pim.CorrectedDeltaV(b_lin);
      if (free_g) {
        A.block<3, 3>(r, nv) = -0.5 * dt * dt * Eigen::Matrix3d::Identity();
        A.block<3, 3>(r + 3, nv) = -dt * Eigen::Matrix3d::Identity();
      } else {
        A.block<3, 2>(r, nv) = -0.5 * dt * dt * B;
        A.block<3, 2>(r + 3, nv) = -dt * B;
        y.segment<3>(r) += 0.5 * dt * dt * g0;
        y.segment<3>(r + 3) += dt * g0;
      }
      if (with_ba) {
        A.block<3, 3>(r, nv + ng + 1) = -Rbi * p.pim.d_p_d_ba();
        A.block<3, 3>(r + 3, nv + ng + 1) = -Rbi * p.pim.d_v_d_ba();
      }
    }
    // Column-normalized least squares, its conditioning, the scale's sigma.
    Eigen::VectorXd col = A.colwise().norm();
    for (int c = 0; c < n; ++c) col(c) = col(c) > 0 ? col(c) : 1.0;
    const Eigen::MatrixXd An = A * col.cwiseInverse().asDiagonal();
    Eigen::VectorXd x;
    double var_s_n = 0.0;  // [(An^T An)^-1]_ss
    double condition = 0.0;
    if (options.solver == AlignmentSolver::kSvd) {
      // BDCSVD (divide and conquer; Jacobi below 16 columns): with 3 velocity unknowns per
      // frame the 10 s scale refresh has ~150 columns, where JacobiSVD took ~10 % of a whole
      // vio run's CPU.
      const Eigen::BDCSVD<Eigen::MatrixXd> svd(An, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const Eigen::VectorXd sv = svd.singularValues();
      if (sv(sv.size() - 1) <= 1e-12 * sv(0)) {
        out.message = "alignment system is singular (no motion?)";
        return out;
      }
      x = svd.solve(y);
      // (An^T An)^-1 = V S^-2 V^T
      const Eigen::VectorXd vs = svd.matrixV().row(nv + ng).transpose();
      var_s_n = (vs.array().square() / sv.array().square()).sum();
      condition = sv(0) / sv(sv.size() - 1);
    } else {
      // The columns have unit norm, so the normal matrix's eigenvalues are the squared
      // singular values; its condition (<= max_condition_number^2 = 4e6 when accepted) costs
      // ~6 of double precision's 16 digits.
      Eigen::MatrixXd N = Eigen::MatrixXd::Zero(n, n);
      N.selfadjointView<Eigen::Lower>().rankUpdate(An.transpose());
      N.triangularView<Eigen::StrictlyUpper>() = N.transpose();
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
      const Eigen::VectorXd d = ldlt.vectorD();
      if (ldlt.info() != Eigen::Success || !(d.minCoeff() > 1e-24 * d.cwiseAbs().maxCoeff())) {
        out.message = "alignment system is singular (no motion?)";
        return out;
      }
      x = ldlt.solve(An.transpose() * y);
      Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
      e(nv + ng) = 1.0;
      var_s_n = ldlt.solve(e)(nv + ng);
      if (stage == kStages - 1) {
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(N, Eigen::EigenvaluesOnly);
        const Eigen::VectorXd ev = eig.eigenvalues();  // ascending
        condition = ev(0) > 0 ? std::sqrt(ev(ev.size() - 1) / ev(0)) : std::numeric_limits<double>::infinity();
      }
    }
    x = (x.array() / col.array()).matrix();
    const Eigen::VectorXd res = A * x - y;
    const double dof = std::max(1, m - n);
    const double sigma2 = res.squaredNorm() / dof;
    // cov(x) = sigma2 (A^T A)^-1 = sigma2 D^-1 (An^T An)^-1 D^-1
    const double var_s = sigma2 * var_s_n / (col(nv + ng) * col(nv + ng));
    for (size_t k = 0; k < used.size(); ++k) v_est[k] = x.segment<3>(3 * static_cast<int>(k));
    s_est = x(nv + ng);
    if (free_g) {
      g_est = x.segment<3>(nv);
      out.gravity_norm_free = g_est.norm();
    } else {
      g_est = g0 + B * x.segment<2>(nv);
      g_est = G * g_est.normalized();
      if (with_ba) ba = x.segment<3>(nv + ng + 1);
    }
    out.condition_number = condition;  // the final stage's (the normal-equation path computes only that one)
    out.scale_rel_sigma = s_est != 0.0 ? std::sqrt(var_s) / std::abs(s_est) : 1e9;
    out.rms_residual = std::sqrt(res.squaredNorm() / m);
    if (free_g && !(g_est.norm() > 0.1)) {
      out.message = "gravity not determined";
      return out;
    }
  }
  bias.accel = ba;
  out.scale = s_est;
  out.gravity_wf = g_est;
  out.bias = bias;
  // World: gravity along -z, minimal rotation from the frontend world.
  out.R_w_wf = SO3(Eigen::Quaterniond::FromTwoVectors(g_est.normalized(), Eigen::Vector3d(0, 0, -1)));
  // Velocities for every frame: the used frames' from the solve, the others by linear
  // interpolation in time (only the last frame's matters to the backend; it is used).
  out.velocities_w.assign(frames.size(), Eigen::Vector3d::Zero());
  for (size_t k = 0; k < frames.size(); ++k) {
    size_t u = 0;
    while (u + 1 < used.size() && used[u + 1] <= k) ++u;
    Eigen::Vector3d v = v_est[u];
    if (used[u] != k && u + 1 < used.size()) {
      const double a = Seconds(frames[k].t_ns - frames[used[u]].t_ns) /
                       Seconds(frames[used[u + 1]].t_ns - frames[used[u]].t_ns);
      v = (1 - a) * v_est[u] + a * v_est[u + 1];
    }
    out.velocities_w[k] = out.R_w_wf * v;
  }
  std::ostringstream msg;
  msg << "scale " << s_est << " (rel. sigma " << out.scale_rel_sigma << "), |g| free " << out.gravity_norm_free
      << ", condition " << out.condition_number << ", " << pairs.size() << " pairs over "
      << Seconds(frames[used.back()].t_ns - frames[0].t_ns) << " s";
  if (!(s_est > 0)) {
    out.message = "rejected: non-positive scale; " + msg.str();
  } else if (std::abs(out.gravity_norm_free - G) / G > options.max_gravity_norm_error) {
    out.message = "rejected: free gravity norm off; " + msg.str();
  } else if (out.condition_number > options.max_condition_number) {
    out.message = "rejected: ill-conditioned (condition number above " + std::to_string(options.max_condition_number) +
                  "); " + msg.str();
  } else if (out.scale_rel_sigma > options.max_scale_rel_sigma) {
    out.message = "rejected: scale poorly conditioned (not enough excitation); " + msg.str();
  } else {
    out.success = true;
    out.message = msg.str();
  }
  return out;
}

}  // namespace dvio
