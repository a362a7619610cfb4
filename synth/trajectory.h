// Smooth continuous-time trajectories for the synthetic sequence generator.
//
// Position: uniform cubic B-spline in R^3 (de Boor; matrix form of Qin, "General matrix
// representations for B-splines", 1998), C2 so the acceleration is continuous.
// Rotation: cumulative cubic B-spline on SO(3) (Kim et al., SIGGRAPH 1995; Lovegrove et al.,
// "Spline Fusion", BMVC 2013, eq. 4-6), with the body angular velocity from the recursion of
// Sommer et al., "Efficient derivative computation for cumulative B-splines on Lie groups",
// CVPR 2020, eq. 16:  omega_j = A_j^T omega_{j-1} + dB_j/du d_j,  A_j = Exp(B_j d_j).
//
// The spline is FITTED to the given poses (least squares for position, windowed rotation
// mean for the control rotations), i.e. it approximates rather than interpolates: raw Vicon
// ground truth differentiated twice would be dominated by its millimetre jitter. The fitted
// spline IS the generated ground truth; fit residuals are reported.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/so3.h"

namespace dvio::synth {

// One timestamped body pose T_w_b (body = IMU frame).
struct PoseSample {
  int64_t t_ns = 0;
  SE3 T_w_b;
};

// Everything the IMU model and the renderer need at one instant.
struct KinematicState {
  int64_t t_ns = 0;
  SE3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();      // velocity of the body origin, world [m/s]
  Eigen::Vector3d a_w = Eigen::Vector3d::Zero();      // acceleration, world [m/s^2]
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  // body angular rate, body frame [rad/s]
};

struct SplineFitOptions {
  // Spacing of the spline knots [s]. 0.05 s follows EuRoC's fastest rotations (about
  // 2 rad/s) to a fraction of a degree while averaging 10 ground-truth samples per knot.
  double knot_spacing_s = 0.05;
  // A gap between consecutive input poses longer than this inside the fitted segment is an
  // error [s].
  double max_gap_s = 0.1;
  // Fewer input poses than this inside the segment is an error.
  int min_poses = 20;
  // Weight of the third-difference (jerk) regulariser of the position fit, relative to one
  // data sample [dimensionless]; keeps knots with few samples well posed.
  double jerk_weight = 1e-3;

  template <typename V>
  void VisitFields(V& v) {
    v("knot_spacing_s", knot_spacing_s, "s", "spacing of the spline knots", opt::Above(0));
    v("max_gap_s", max_gap_s, "s", "a longer gap between input poses is an error", opt::Above(0));
    v("min_poses", min_poses, "poses", "fewer input poses in the segment is an error", opt::Min(4));
    v("jerk_weight", jerk_weight, "-", "jerk regulariser relative to one data sample", opt::Min(0));
  }
};

// Fit quality against the input poses inside the segment.
struct SplineFitReport {
  int num_poses = 0;
  double position_rms_m = 0.0;
  double position_max_m = 0.0;
  double rotation_rms_rad = 0.0;
  double rotation_max_rad = 0.0;
};

class SplineTrajectory {
 public:
  // Fits the spline to the poses within [t_begin_ns, t_end_ns]. `source` names the input in
  // error messages. Throws std::runtime_error when the segment lies outside the poses, has a
  // gap longer than options.max_gap_s, too few poses, or non-increasing timestamps.
  static SplineTrajectory Fit(const std::vector<PoseSample>& poses, int64_t t_begin_ns,
                              int64_t t_end_ns, const SplineFitOptions& options,
                              const std::string& source);

  // Direct construction from control points (knot i at t0_ns + i * dt). Valid on
  // [t0_ns, t0_ns + (n - 3) dt]; needs n >= 4.
  SplineTrajectory(int64_t t0_ns, double knot_spacing_s, std::vector<Eigen::Vector3d> positions,
                   std::vector<SO3> rotations);

  // State at t_ns (clamped to [begin_ns, end_ns]).
  KinematicState Evaluate(int64_t t_ns) const;
  // The same, with a sub-nanosecond offset in seconds (used for high-rate integration).
  KinematicState EvaluateSeconds(double t_s_from_begin) const;

  int64_t begin_ns() const { return begin_ns_; }
  int64_t end_ns() const { return end_ns_; }
  double duration_s() const { return (end_ns_ - begin_ns_) * 1e-9; }
  const SplineFitReport& fit_report() const { return report_; }

 private:
  int64_t knot0_ns_;  // time of knot 0 (the spline's own origin)
  int64_t begin_ns_;  // valid range [begin_ns_, end_ns_] within the spline's domain
  int64_t end_ns_;
  double dt_s_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<SO3> rotations_;
  std::vector<Eigen::Vector3d> deltas_;  // Log(R_i^-1 R_{i+1})
  SplineFitReport report_;
};

// The built-in flight in the Vicon-room frame: take-off from the floor at about
// (0.0, 0.4, 0.25) m, climb to 1.3 m, then figure-eight loops of about 3 x 1.6 m with yaw
// turns. EuRoC-like: speeds up to about 1 m/s, rotation rates up to about 1 rad/s, the
// camera (body z) looking forward and about 20 degrees down, body x up.
struct ProceduralFlightOptions {
  double takeoff_s = 2.0;         // duration of the climb [s]
  double hover_s = 0.5;           // standstill before the climb [s]
  double loop_period_s = 12.0;    // one figure-eight [s]
  double loop_radius_x_m = 1.5;   // half-extent of the figure-eight along x [m]
  double loop_radius_y_m = 0.8;   // half-extent along y [m]
  double cruise_height_m = 1.3;   // [m]
  double yaw_rate_rad_s = 0.35;   // mean yaw drift [rad/s]
  double yaw_wobble_rad = 0.6;    // amplitude of the yaw oscillation [rad]
  double camera_tilt_rad = 0.35;  // downward pitch of the camera axis [rad]

  template <typename V>
  void VisitFields(V& v) {
    v("takeoff_s", takeoff_s, "s", "duration of the climb", opt::Above(0));
    v("hover_s", hover_s, "s", "standstill before the climb", opt::Min(0));
    v("loop_period_s", loop_period_s, "s", "one figure-eight", opt::Above(0));
    v("loop_radius_x_m", loop_radius_x_m, "m", "half-extent of the figure-eight along x", opt::Min(0));
    v("loop_radius_y_m", loop_radius_y_m, "m", "half-extent along y", opt::Min(0));
    v("cruise_height_m", cruise_height_m, "m", "");
    v("yaw_rate_rad_s", yaw_rate_rad_s, "rad/s", "mean yaw drift");
    v("yaw_wobble_rad", yaw_wobble_rad, "rad", "amplitude of the yaw oscillation");
    v("camera_tilt_rad", camera_tilt_rad, "rad", "downward pitch of the camera axis");
  }
};

// Samples the closed-form flight at 200 Hz over [0, duration_s] and fits it like a ground
// truth (so both sources go through the same spline code).
SplineTrajectory MakeProceduralFlight(const ProceduralFlightOptions& options, int64_t t0_ns,
                                      double duration_s,
                                      const SplineFitOptions& fit = SplineFitOptions());

// The closed-form procedural pose at t seconds (exposed for tests).
SE3 ProceduralPose(const ProceduralFlightOptions& options, double t_s);

}  // namespace dvio::synth
