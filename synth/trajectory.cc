// Cubic B-spline trajectories: see trajectory.h for the papers and equations.
#include "dvio/synth/trajectory.h"

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dvio::synth {
namespace {

// Uniform cubic B-spline basis (Qin 1998, matrix form) at s in [0, 1] and its derivatives
// with respect to s.
void Basis(double s, double b[4], double db[4], double ddb[4]) {
  const double s2 = s * s, s3 = s2 * s, m = 1.0 - s;
  b[0] = m * m * m / 6.0;
  b[1] = (3.0 * s3 - 6.0 * s2 + 4.0) / 6.0;
  b[2] = (-3.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0;
  b[3] = s3 / 6.0;
  if (db != nullptr) {
    db[0] = -0.5 * m * m;
    db[1] = (9.0 * s2 - 12.0 * s) / 6.0;
    db[2] = (-9.0 * s2 + 6.0 * s + 3.0) / 6.0;
    db[3] = 0.5 * s2;
  }
  if (ddb != nullptr) {
    ddb[0] = m;
    ddb[1] = 3.0 * s - 2.0;
    ddb[2] = -3.0 * s + 1.0;
    ddb[3] = s;
  }
}

// Cumulative basis B~_j = sum_{k >= j} B_k for j = 1..3 and d/ds.
void CumulativeBasis(double s, double bt[3], double dbt[3]) {
  const double s2 = s * s, s3 = s2 * s, m = 1.0 - s;
  bt[0] = 1.0 - m * m * m / 6.0;
  bt[1] = (-2.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0;
  bt[2] = s3 / 6.0;
  dbt[0] = 0.5 * m * m;
  dbt[1] = 0.5 * (-2.0 * s2 + 2.0 * s + 1.0);
  dbt[2] = 0.5 * s2;
}

std::string FormatTime(int64_t t_ns) {
  std::ostringstream out;
  out.precision(15);
  out << t_ns * 1e-9 << " s (" << t_ns << " ns)";
  return out.str();
}

// Mean of unit quaternions (sign-aligned to `reference`), weighted; Markley et al. 2007's
// eigenvector mean reduces to the normalized sum for the small spreads used here.
Eigen::Quaterniond WeightedMean(const std::vector<std::pair<Eigen::Quaterniond, double>>& qs,
                                const Eigen::Quaterniond& reference) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const auto& [q, w] : qs) {
    Eigen::Vector4d c = q.coeffs();
    if (c.dot(reference.coeffs()) < 0.0) c = -c;
    sum += w * c;
  }
  Eigen::Quaterniond mean(sum(3), sum(0), sum(1), sum(2));
  return mean.normalized();
}

}  // namespace

SplineTrajectory::SplineTrajectory(int64_t t0_ns, double knot_spacing_s,
                                   std::vector<Eigen::Vector3d> positions,
                                   std::vector<SO3> rotations)
    : knot0_ns_(t0_ns),
      begin_ns_(t0_ns),
      dt_s_(knot_spacing_s),
      positions_(std::move(positions)),
      rotations_(std::move(rotations)) {
  if (positions_.size() < 4 || positions_.size() != rotations_.size() || !(dt_s_ > 0.0)) {
    throw std::invalid_argument("SplineTrajectory: need >= 4 matching control points and dt > 0");
  }
  end_ns_ = knot0_ns_ + static_cast<int64_t>(std::llround((positions_.size() - 3) * dt_s_ * 1e9));
  deltas_.resize(rotations_.size() - 1);
  for (size_t k = 0; k + 1 < rotations_.size(); ++k) {
    deltas_[k] = (rotations_[k].inverse() * rotations_[k + 1]).Log();
  }
}

KinematicState SplineTrajectory::Evaluate(int64_t t_ns) const {
  KinematicState state = EvaluateSeconds((t_ns - begin_ns_) * 1e-9);
  state.t_ns = std::clamp(t_ns, begin_ns_, end_ns_);
  return state;
}

KinematicState SplineTrajectory::EvaluateSeconds(double t_s) const {
  const int n = static_cast<int>(positions_.size());
  const double t_clamped = std::clamp(t_s, 0.0, (end_ns_ - begin_ns_) * 1e-9);
  const double u = ((begin_ns_ - knot0_ns_) * 1e-9 + t_clamped) / dt_s_;
  const int i = std::clamp(static_cast<int>(std::floor(u)), 0, n - 4);
  const double s = std::clamp(u - i, 0.0, 1.0);

  double b[4], db[4], ddb[4];
  Basis(s, b, db, ddb);
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = p, a = p;
  for (int j = 0; j < 4; ++j) {
    p += b[j] * positions_[i + j];
    v += db[j] * positions_[i + j];
    a += ddb[j] * positions_[i + j];
  }
  v /= dt_s_;
  a /= dt_s_ * dt_s_;

  // Cumulative SO(3) spline and the body-rate recursion (Sommer et al. 2020, eq. 16).
  double bt[3], dbt[3];
  CumulativeBasis(s, bt, dbt);
  SO3 R = rotations_[i];
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d& d = deltas_[i + j];
    const SO3 A = SO3::Exp(bt[j] * d);
    R = R * A;
    omega = A.inverse() * omega + dbt[j] * d;
  }
  KinematicState state;
  state.t_ns = begin_ns_ + static_cast<int64_t>(std::llround(t_clamped * 1e9));
  state.T_w_b = SE3(R, p);
  state.v_w = v;
  state.a_w = a;
  state.omega_b = omega / dt_s_;
  return state;
}

SplineTrajectory SplineTrajectory::Fit(const std::vector<PoseSample>& poses, int64_t t_begin_ns,
                                       int64_t t_end_ns, const SplineFitOptions& options,
                                       const std::string& source) {
  if (poses.size() < 2) {
    throw std::runtime_error(source + ": only " + std::to_string(poses.size()) +
                             " poses; a trajectory needs at least " +
                             std::to_string(options.min_poses));
  }
  for (size_t k = 1; k < poses.size(); ++k) {
    if (poses[k].t_ns <= poses[k - 1].t_ns) {
      throw std::runtime_error(source + ": pose " + std::to_string(k) + " at " +
                               FormatTime(poses[k].t_ns) + " is not after the previous one");
    }
  }
  if (t_end_ns <= t_begin_ns) throw std::runtime_error(source + ": empty time segment");
  if (t_begin_ns < poses.front().t_ns || t_end_ns > poses.back().t_ns) {
    throw std::runtime_error(source + ": requested segment [" + FormatTime(t_begin_ns) + ", " +
                             FormatTime(t_end_ns) + "] is outside the trajectory [" +
                             FormatTime(poses.front().t_ns) + ", " +
                             FormatTime(poses.back().t_ns) + "]");
  }
  const double dt = options.knot_spacing_s;
  const int64_t dt_ns = static_cast<int64_t>(std::llround(dt * 1e9));
  // Knot origin two spacings before the segment so that the segment's ends are fitted with
  // data on both sides when the input extends beyond it.
  const int64_t knot0_ns = t_begin_ns - 2 * dt_ns;
  const int num_segments = static_cast<int>((t_end_ns - knot0_ns + dt_ns - 1) / dt_ns) + 2;
  const int n = num_segments + 3;
  const int64_t domain_end_ns = knot0_ns + static_cast<int64_t>(num_segments) * dt_ns;

  // Input poses used by the fit, gap check inside the requested segment.
  std::vector<const PoseSample*> used;
  int in_segment = 0;
  const int64_t max_gap_ns = static_cast<int64_t>(options.max_gap_s * 1e9);
  for (size_t k = 0; k < poses.size(); ++k) {
    const int64_t t = poses[k].t_ns;
    if (t >= knot0_ns && t <= domain_end_ns) used.push_back(&poses[k]);
    if (t >= t_begin_ns && t <= t_end_ns) ++in_segment;
    if (k > 0 && t > t_begin_ns && poses[k - 1].t_ns < t_end_ns &&
        t - poses[k - 1].t_ns > max_gap_ns) {
      throw std::runtime_error(source + ": gap of " + std::to_string((t - poses[k - 1].t_ns) * 1e-9) +
                               " s before pose " + std::to_string(k) + " at " + FormatTime(t) +
                               " (more than max_gap_s = " + std::to_string(options.max_gap_s) +
                               ")");
    }
  }
  if (in_segment < options.min_poses) {
    throw std::runtime_error(source + ": only " + std::to_string(in_segment) +
                             " poses inside the requested segment; need at least " +
                             std::to_string(options.min_poses));
  }

  // Position: least squares on the control points, sum_k |p(t_k) - p_k|^2 + w |D3 c|^2.
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
  for (const PoseSample* pose : used) {
    const double u = (pose->t_ns - knot0_ns) * 1e-9 / dt;
    const int i = std::clamp(static_cast<int>(std::floor(u)), 0, n - 4);
    double b[4];
    Basis(std::clamp(u - i, 0.0, 1.0), b, nullptr, nullptr);
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) triplets.emplace_back(i + r, i + c, b[r] * b[c]);
      rhs.row(i + r) += b[r] * pose->T_w_b.translation().transpose();
    }
  }
  const double d3[4] = {-1.0, 3.0, -3.0, 1.0};
  for (int i = 0; i + 3 < n; ++i) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) triplets.emplace_back(i + r, i + c, options.jerk_weight * d3[r] * d3[c]);
    }
  }
  Eigen::SparseMatrix<double> normal(n, n);
  normal.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(normal);
  if (ldlt.info() != Eigen::Success) {
    throw std::runtime_error(source + ": spline position fit is singular");
  }
  const Eigen::MatrixXd control = ldlt.solve(rhs);
  std::vector<Eigen::Vector3d> positions(n);
  for (int k = 0; k < n; ++k) positions[k] = control.row(k).transpose();

  // Rotation: control k sits at time knot0 + (k - 1) dt (where the cumulative spline is
  // closest to it). Targets are triangle-weighted means over +-dt; a fixed-point iteration
  // then moves the controls until the curve passes through the targets at those times.
  std::vector<SO3> targets(n);
  size_t cursor = 0;
  Eigen::Quaterniond reference = used.front()->T_w_b.rotation().quaternion();
  for (int k = 0; k < n; ++k) {
    const int64_t tc = knot0_ns + (k - 1) * dt_ns;
    while (cursor < used.size() && used[cursor]->t_ns < tc - dt_ns) ++cursor;
    std::vector<std::pair<Eigen::Quaterniond, double>> window;
    for (size_t m = cursor; m < used.size() && used[m]->t_ns <= tc + dt_ns; ++m) {
      const double w = 1.0 - std::abs((used[m]->t_ns - tc) * 1e-9) / dt;
      if (w > 0.0) window.emplace_back(used[m]->T_w_b.rotation().quaternion(), w);
    }
    if (window.empty()) {  // beyond the data: hold the nearest pose
      const PoseSample* nearest = tc < used.front()->t_ns ? used.front() : used.back();
      if (tc > used.front()->t_ns && tc < used.back()->t_ns) {
        nearest = *std::min_element(used.begin(), used.end(), [tc](auto* a, auto* b) {
          return std::llabs(a->t_ns - tc) < std::llabs(b->t_ns - tc);
        });
      }
      window.emplace_back(nearest->T_w_b.rotation().quaternion(), 1.0);
    }
    reference = WeightedMean(window, reference);
    targets[k] = SO3(reference);
  }
  std::vector<SO3> rotations = targets;
  for (int iteration = 0; iteration < 8; ++iteration) {
    SplineTrajectory current(knot0_ns, dt, positions, rotations);
    for (int k = 1; k + 1 < n; ++k) {
      const SO3 curve = current.EvaluateSeconds((k - 1) * dt).T_w_b.rotation();
      rotations[k] = rotations[k] * SO3::Exp((curve.inverse() * targets[k]).Log());
    }
  }

  SplineTrajectory spline(knot0_ns, dt, std::move(positions), std::move(rotations));
  // Fit report over the requested segment, then restrict the valid range to it.
  SplineFitReport report;
  double sum_p = 0.0, sum_r = 0.0;
  for (const PoseSample* pose : used) {
    if (pose->t_ns < t_begin_ns || pose->t_ns > t_end_ns) continue;
    const SE3 fitted = spline.Evaluate(pose->t_ns).T_w_b;
    const double ep = (fitted.translation() - pose->T_w_b.translation()).norm();
    const double er = (fitted.rotation().inverse() * pose->T_w_b.rotation()).Log().norm();
    sum_p += ep * ep;
    sum_r += er * er;
    report.position_max_m = std::max(report.position_max_m, ep);
    report.rotation_max_rad = std::max(report.rotation_max_rad, er);
    ++report.num_poses;
  }
  report.position_rms_m = std::sqrt(sum_p / report.num_poses);
  report.rotation_rms_rad = std::sqrt(sum_r / report.num_poses);
  spline.report_ = report;
  spline.begin_ns_ = t_begin_ns;
  spline.end_ns_ = t_end_ns;
  return spline;
}

namespace {
// Quintic smoothstep: 0 for x <= 0, 1 for x >= 1, C2 in between.
double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}
}  // namespace

SE3 ProceduralPose(const ProceduralFlightOptions& o, double t_s) {
  const Eigen::Vector3d start(0.0, 0.4, 0.25);
  const double climb = SmoothStep((t_s - o.hover_s) / o.takeoff_s);
  const double tau = std::max(0.0, t_s - o.hover_s - 0.5 * o.takeoff_s);  // loops start mid-climb
  const double ramp = SmoothStep(tau / 3.0);
  const double w = 2.0 * M_PI / o.loop_period_s;
  // Figure-eight: x = Rx sin(w tau), y = Ry sin(2 w tau); the amplitude ramps in so the
  // velocity is continuous at the start.
  Eigen::Vector3d p = start;
  p.x() += ramp * o.loop_radius_x_m * std::sin(w * tau);
  p.y() += ramp * o.loop_radius_y_m * std::sin(2.0 * w * tau);
  p.z() += climb * (o.cruise_height_m - start.z()) + ramp * 0.25 * std::sin(0.6 * tau);

  const double yaw = 0.3 + ramp * (o.yaw_rate_rad_s * tau + o.yaw_wobble_rad * std::sin(0.5 * tau));
  const double pitch = o.camera_tilt_rad + ramp * 0.1 * std::sin(0.9 * tau);
  const double roll = ramp * 0.08 * std::sin(1.3 * tau);
  // R0 maps body axes to a level, yaw-0 frame: body x up, body y right, body z forward
  // (world x), as on the EuRoC MAV whose camera looks along body z.
  Eigen::Matrix3d R0;
  R0.col(0) = Eigen::Vector3d(0, 0, 1);
  R0.col(1) = Eigen::Vector3d(0, -1, 0);
  R0.col(2) = Eigen::Vector3d(1, 0, 0);
  const Eigen::Matrix3d R_w_b = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix() *
                                R0;
  return SE3(SO3::FromMatrix(R_w_b), p);
}

SplineTrajectory MakeProceduralFlight(const ProceduralFlightOptions& options, int64_t t0_ns,
                                      double duration_s, const SplineFitOptions& fit) {
  if (!(duration_s > 0.0)) throw std::invalid_argument("procedural flight: duration must be > 0");
  std::vector<PoseSample> poses;
  const int64_t step_ns = 5'000'000;  // 200 Hz
  const int64_t margin_ns = 500'000'000;
  const int64_t end_ns = t0_ns + static_cast<int64_t>(std::llround(duration_s * 1e9));
  for (int64_t t = t0_ns - margin_ns; t <= end_ns + margin_ns; t += step_ns) {
    poses.push_back({t, ProceduralPose(options, (t - t0_ns) * 1e-9)});
  }
  return SplineTrajectory::Fit(poses, t0_ns, end_ns, fit, "procedural flight");
}

}  // namespace dvio::synth
