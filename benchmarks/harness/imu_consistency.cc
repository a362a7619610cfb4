// Real-data consistency and dead-reckoning evaluation (see imu_consistency.h).
#include "dvio/benchmarks/harness/imu_consistency.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "dvio/factors/imu_factor.h"

namespace dvio {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  if (v.size() % 2 == 1) return v[n];
  const double hi = v[n];
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + n));
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double BlockNees(const Eigen::Vector3d& r, const Eigen::Matrix3d& cov) { return r.dot(cov.ldlt().solve(r)); }

bool Covered(const std::vector<ImuSample>& imu, int64_t t0, int64_t t1) {
  return !imu.empty() && imu.front().t_ns <= t0 && imu.back().t_ns >= t1;
}

constexpr double kRadToDeg = 180.0 / M_PI;

}  // namespace

ImuBias GroundTruthBias(const TrajectoryState& s) {
  return ImuBias(s.gyro_bias_rad_s.value_or(Eigen::Vector3d::Zero()),
                 s.accel_bias_m_s2.value_or(Eigen::Vector3d::Zero()));
}

NavState GroundTruthNavState(const Trajectory& gt, size_t index) {
  const TrajectoryState& s = gt.states.at(index);
  NavState n;
  n.R_w_b = s.T_w_b.rotation();
  n.p_w_b = s.T_w_b.translation();
  if (s.v_w_b) {
    n.v_w_b = *s.v_w_b;
  } else {
    const size_t a = index == 0 ? 0 : index - 1;
    const size_t b = std::min(index + 1, gt.states.size() - 1);
    if (a == b) throw std::invalid_argument("ground truth has one state: no velocity");
    const double dt = 1e-9 * static_cast<double>(gt.states[b].t_ns - gt.states[a].t_ns);
    n.v_w_b = (gt.states[b].T_w_b.translation() - gt.states[a].T_w_b.translation()) / dt;
  }
  return n;
}

std::vector<ImuConsistencyRow> EvaluateImuConsistency(const std::vector<ImuSample>& imu, const Trajectory& gt,
                                                      const ImuParams& params,
                                                      const ImuEvaluationOptions& options) {
  if (!gt.HasVelocityAndBiases()) {
    throw std::invalid_argument("IMU consistency needs ground truth with velocity and biases (ASL gt csv)");
  }
  const auto& st = gt.states;
  if (st.size() < 2) throw std::invalid_argument("ground truth has fewer than 2 states");
  const double period = 1e-9 * static_cast<double>(st.back().t_ns - st.front().t_ns) / (st.size() - 1);
  std::vector<ImuConsistencyRow> rows;
  for (double window : options.windows_s) {
    const int n = std::max(1, static_cast<int>(std::lround(window / period)));
    std::vector<double> norms, nees, nees_r, nees_v, nees_p, err_r, err_v, err_p, lengths;
    for (size_t k = 0; k + n < st.size(); k += std::max(1, options.consistency_stride)) {
      const TrajectoryState& a = st[k];
      const TrajectoryState& b = st[k + n];
      if (!Covered(imu, a.t_ns, b.t_ns)) continue;
      const ImuBias bias = GroundTruthBias(a);
      ImuPreintegration pim = ImuPreintegration::Integrate(params, bias, imu, a.t_ns, b.t_ns);
      const Eigen::Matrix<double, 9, 9> cov = pim.covariance();
      const ImuFactor factor(Key('x', 0), Key('v', 0), Key('x', 1), Key('v', 1), Key('b', 0), std::move(pim));
      const Eigen::Matrix<double, 9, 1> r =
          factor.Evaluate(a.T_w_b, *a.v_w_b, b.T_w_b, *b.v_w_b, bias, nullptr, nullptr, nullptr, nullptr, nullptr);
      Eigen::VectorXd e = r;
      factor.noise_model().WhitenInPlace(e.data());
      norms.push_back(e.norm());
      nees.push_back(e.squaredNorm());
      nees_r.push_back(BlockNees(r.segment<3>(0), cov.block<3, 3>(0, 0)));
      nees_v.push_back(BlockNees(r.segment<3>(3), cov.block<3, 3>(3, 3)));
      nees_p.push_back(BlockNees(r.segment<3>(6), cov.block<3, 3>(6, 6)));
      err_r.push_back(r.segment<3>(0).norm() * kRadToDeg);
      err_v.push_back(r.segment<3>(3).norm());
      err_p.push_back(r.segment<3>(6).norm());
      lengths.push_back(1e-9 * static_cast<double>(b.t_ns - a.t_ns));
    }
    ImuConsistencyRow row;
    row.window_s = window;
    row.count = static_cast<int>(norms.size());
    row.actual_window_s = Mean(lengths);
    row.median_whitened_norm = Median(norms);
    row.mean_nees = Mean(nees);
    row.mean_nees_rotation = Mean(nees_r);
    row.mean_nees_velocity = Mean(nees_v);
    row.mean_nees_position = Mean(nees_p);
    row.median_rotation_error_deg = Median(err_r);
    row.median_velocity_error_m_s = Median(err_v);
    row.median_position_error_m = Median(err_p);
    rows.push_back(row);
  }
  return rows;
}

std::vector<DeadReckoningRow> EvaluateDeadReckoning(const std::vector<ImuSample>& imu, const Trajectory& gt,
                                                    const ImuParams& params,
                                                    const ImuEvaluationOptions& options) {
  const auto& st = gt.states;
  if (st.size() < 2) throw std::invalid_argument("ground truth has fewer than 2 states");
  const double period = 1e-9 * static_cast<double>(st.back().t_ns - st.front().t_ns) / (st.size() - 1);
  const int stride = std::max(1, static_cast<int>(std::lround(options.dead_reckoning_stride_s / period)));
  std::vector<DeadReckoningRow> rows;
  for (double horizon : options.horizons_s) {
    const int n = std::max(1, static_cast<int>(std::lround(horizon / period)));
    std::vector<double> err, err_r;
    for (size_t k = 0; k + n < st.size(); k += stride) {
      if (!Covered(imu, st[k].t_ns, st[k + n].t_ns)) continue;
      const ImuBias bias = GroundTruthBias(st[k]);
      const ImuPreintegration pim = ImuPreintegration::Integrate(params, bias, imu, st[k].t_ns, st[k + n].t_ns);
      const NavState pred = pim.Predict(GroundTruthNavState(gt, k), bias);
      err.push_back((pred.p_w_b - st[k + n].T_w_b.translation()).norm());
      err_r.push_back((pred.R_w_b.inverse() * st[k + n].T_w_b.rotation()).Log().norm() * kRadToDeg);
    }
    DeadReckoningRow row;
    row.horizon_s = horizon;
    row.count = static_cast<int>(err.size());
    row.mean_position_error_m = Mean(err);
    row.median_position_error_m = Median(err);
    row.max_position_error_m = err.empty() ? std::nan("") : *std::max_element(err.begin(), err.end());
    row.median_rotation_error_deg = Median(err_r);
    rows.push_back(row);
  }
  return rows;
}

std::string FormatConsistencyTable(const std::vector<ImuConsistencyRow>& rows) {
  std::ostringstream out;
  out << "| window [s] | actual [s] | windows | median |e| (2.89) | mean NEES (9) | NEES rot (3) | NEES vel (3) "
         "| NEES pos (3) | median |r_R| [deg] | median |r_v| [m/s] | median |r_p| [m] |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof(buf), "| %.2f | %.3f | %d | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g |\n",
                  r.window_s, r.actual_window_s, r.count, r.median_whitened_norm, r.mean_nees, r.mean_nees_rotation,
                  r.mean_nees_velocity, r.mean_nees_position, r.median_rotation_error_deg,
                  r.median_velocity_error_m_s, r.median_position_error_m);
    out << buf;
  }
  return out.str();
}

std::string FormatDeadReckoningTable(const std::vector<DeadReckoningRow>& rows) {
  std::ostringstream out;
  out << "| horizon [s] | starts | mean pos err [m] | median pos err [m] | max pos err [m] | median rot err [deg] |\n"
      << "|---|---|---|---|---|---|\n";
  char buf[256];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof(buf), "| %.1f | %d | %.4g | %.4g | %.4g | %.3g |\n", r.horizon_s, r.count,
                  r.mean_position_error_m, r.median_position_error_m, r.max_position_error_m,
                  r.median_rotation_error_deg);
    out << buf;
  }
  return out.str();
}

}  // namespace dvio
