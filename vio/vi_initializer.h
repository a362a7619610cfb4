// Visual-inertial initialization of the vio System (issue 12, item 2):
//
//   DetectStaticStart   the sensor at rest at the beginning of the IMU stream (every EuRoC
//                       sequence starts so): the longest prefix whose consecutive windows
//                       all have small accelerometer / gyroscope spread and a specific force
//                       of magnitude ~g. Gives gravity in the body frame (-mean accel,
//                       scaled to |g|) and the gyro bias (mean gyro) before any parallax.
//   AlignVisualInertial the closed-form alignment after the monocular initializer succeeded
//                       (VINS-Mono, Qin et al. T-RO 2018 sec. V-B; ORB-SLAM3's inertial-only
//                       init is its MAP analogue): from the frontend's up-to-scale camera
//                       poses of the first frames and the IMU between them,
//                         1. gyro bias: Gauss-Newton on sum |Log(dR(b_g)^T R_bi^T R_bj)|^2
//                            (dR preintegrated, first-order bias correction, 3 iterations);
//                         2. linear least squares for the metric scale s, gravity g (in the
//                            frontend world) and every frame's velocity v_i from
//                              s (pc_j - pc_i) - v_i dt - g dt^2/2 = R_bi dp_ij - (R_cj - R_ci) p_cb
//                              v_j - v_i - g dt                 = R_bi dv_ij
//                            (pc: camera centres in frontend units, R_bi = R_wc_i R_cb, p_cb
//                            the body origin in the camera frame [m]);
//                         3. gravity refinement with |g| fixed (2-dof tangent, 4 iterations),
//                            optionally with the accelerometer bias (3 more unknowns through
//                            the preintegration's bias Jacobians).
//                       Accepted if s > 0, | |g_free| - |g| | / |g| < max_gravity_norm_error
//                       and the scale's relative standard deviation (from the residual and
//                       the normal matrix) < max_scale_rel_sigma; else the caller retries
//                       with more frames. The conditioning measure reported is that relative
//                       sigma and the condition number of the column-normalized system.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/factors/imu_params.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/variables.h"
#include "dvio/io/imu_data.h"

namespace dvio {

// How AlignVisualInertial solves its column-normalized least squares (ViInitOptions::solver).
//  kNormalEquations: Cholesky (LDLT) of the normal matrix; the condition number from its
//                    eigenvalues (cond(A) = sqrt(cond(A^T A))) at the final stage only.
//  kSvd:             the original BDCSVD of the whole system at every stage (kept for
//                    comparison; the same solution to ~1e-10 relative, 5-10x the cost: on
//                    V1_02_s7.5-replay `--mode vio` the 10 s scale refreshes took ~11 % of the
//                    run's CPU, ~90 ms each).
enum class AlignmentSolver { kNormalEquations, kSvd };

struct ViInitOptions {
  // Static start: consecutive windows of this length [s], each with a spread (RMS
  // deviation from its mean; rotor vibration of a MAV at rest on the ground is large) below
  // static_accel_std [m/s^2] and static_gyro_std [rad/s], | |mean accel| - |g| | below
  // static_gravity_tolerance [m/s^2], and a mean within static_mean_accel_change [m/s^2] /
  // static_mean_gyro_change [rad/s] of the prefix's mean so far (what really detects motion:
  // on the real V1_01 at rest the window means stay within ~0.05 m/s^2 and 0.003 rad/s
  // while the spread is 0.2-1.2 m/s^2). A static start needs static_min_duration_s [s].
  double static_window_s = 0.2;
  double static_accel_std = 2.0;
  double static_gyro_std = 0.3;
  double static_gravity_tolerance = 0.5;
  double static_mean_accel_change = 0.15;
  double static_mean_gyro_change = 0.01;
  double static_min_duration_s = 0.3;
  // Alignment: first attempt once the frontend has tracked this long since its
  // initialization (3 s: on the default rendered flight 1.5 s gave a 5% scale error that
  // the backend then amplified, 3 s 0.5%) [s]; retried every retry_interval_s [s] (more
  // frames) until
  // max_window_s [s] of frames (then the oldest frames slide out).
  double min_window_s = 3.0;
  double retry_interval_s = 0.5;
  double max_window_s = 6.0;
  // Frame pairs of the alignment are at least this far apart [s] (longer intervals carry
  // more acceleration signal per unit of IMU noise).
  double pair_interval_s = 0.2;
  double max_gravity_norm_error = 0.1;  // [-] relative
  // 0.01, the refresh's acceptance (SystemOptions::scale_refresh_max_rel_sigma): with 0.02 the
  // first scale was 1.5-3.5 % off on 4 of the ten replay segments (MH_01_s90 4.5 %, 1.6 % at
  // the end); with 0.01 at most 2.2 % (0.9 % rms), one more second of frames (mean SE(3)
  // 0.120 -> 0.070 % of path, every scale error <= 0.6 %).
  double max_scale_rel_sigma = 0.01;    // [-]
  // ... relaxed to relaxed_scale_rel_sigma [-] once attempts have been rejected for
  // relax_after_s [s] (from the first attempt): with the real EuRoC IMU on rendered frames
  // (V1_01_s4, `dvio synth --real-imu`) the relative sigma stays at 1.0-2.0 % for the whole
  // 30 s, so 0.01 alone never initializes there (0.02 did, at 9.5 s). The system layer
  // (vio/system.cc TryAlignment) applies it; AlignVisualInertial itself uses max_scale_rel_sigma.
  double relaxed_scale_rel_sigma = 0.02;  // [-]
  double relax_after_s = 8.0;             // [s]
  // The accelerometer bias in the refinement: without it a EuRoC-size bias (0.1 m/s^2)
  // costs 1-8% of scale over 1.5-3 s windows (ground-truth poses of the default rendered
  // flight); with it < 1%, but the system is worse conditioned, hence max_condition_number.
  bool estimate_accel_bias = true;
  double max_condition_number = 2000.0;  // [-] of the column-normalized final system
  AlignmentSolver solver = AlignmentSolver::kNormalEquations;

  template <typename V>
  void VisitFields(V& v) {
    v("static_window_s", static_window_s, "s", "static start test window", opt::Above(0));
    v("static_accel_std", static_accel_std, "m/s^2", "spread of a static window below this", opt::Above(0));
    v("static_gyro_std", static_gyro_std, "rad/s", "", opt::Above(0));
    v("static_gravity_tolerance", static_gravity_tolerance, "m/s^2", "| |mean accel| - |g| | below this",
      opt::Above(0));
    v("static_mean_accel_change", static_mean_accel_change, "m/s^2", "window mean within this of the prefix's",
      opt::Above(0));
    v("static_mean_gyro_change", static_mean_gyro_change, "rad/s", "", opt::Above(0));
    v("static_min_duration_s", static_min_duration_s, "s", "a static start needs this long", opt::Min(0));
    v("min_window_s", min_window_s, "s", "alignment: first attempt after this much tracking", opt::Above(0));
    v("retry_interval_s", retry_interval_s, "s", "", opt::Above(0));
    v("max_window_s", max_window_s, "s", "frames older than this slide out", opt::Above(0));
    v("pair_interval_s", pair_interval_s, "s", "frame pairs of the alignment at least this far apart",
      opt::Above(0));
    v("max_gravity_norm_error", max_gravity_norm_error, "-", "relative", opt::Above(0));
    v("max_scale_rel_sigma", max_scale_rel_sigma, "-", "accept the first alignment below this", opt::Above(0));
    v("relaxed_scale_rel_sigma", relaxed_scale_rel_sigma, "-", "... or below this after relax_after_s of attempts",
      opt::Above(0));
    v("relax_after_s", relax_after_s, "s", "of rejected attempts, from the first", opt::Min(0));
    v("estimate_accel_bias", estimate_accel_bias, "", "accel bias in the alignment");
    v("max_condition_number", max_condition_number, "-", "of the column-normalized final system", opt::Above(0));
    v("alignment_solver", solver, "", "normal (Cholesky of the normal matrix) or svd (the original, 5-10x slower)",
      opt::Names<AlignmentSolver>{{{"normal", AlignmentSolver::kNormalEquations}, {"svd", AlignmentSolver::kSvd}}});
  }
};

// Throws std::invalid_argument naming the option.
void ValidateViInitOptions(const ViInitOptions& options);
inline void ValidateOptions(const ViInitOptions& options) { ValidateViInitOptions(options); }

struct StaticStart {
  bool detected = false;
  int64_t t_begin_ns = 0, t_end_ns = 0;  // the static prefix
  Eigen::Vector3d gravity_b = Eigen::Vector3d::Zero();  // gravity in the body frame [m/s^2]
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // [rad/s]
  double accel_std = 0.0, gyro_std = 0.0;  // largest window spreads seen in the prefix
  std::string message;                    // why not, or a summary
};

// `imu`: time-sorted samples from the stream's start; gravity magnitude from `params`.
StaticStart DetectStaticStart(const std::vector<ImuSample>& imu, const ImuParams& params,
                              const ViInitOptions& options);

// One frontend frame of the alignment: its time and CAMERA pose in the frontend's world
// (monocular, arbitrary scale).
struct AlignmentFrame {
  uint64_t frame_id = 0;
  int64_t t_ns = 0;
  SE3 T_wf_c;
};

struct AlignmentResult {
  bool success = false;
  std::string message;  // why not, or a summary
  double scale = 0.0;   // metric = scale * frontend units
  // Rotation from the frontend world to the gravity-aligned world (gravity along -z,
  // minimal rotation: the frontend's yaw is kept).
  SO3 R_w_wf;
  Eigen::Vector3d gravity_wf = Eigen::Vector3d::Zero();  // gravity in the frontend world [m/s^2]
  double gravity_norm_free = 0.0;  // |g| of the unconstrained solve [m/s^2]
  ImuBias bias;
  std::vector<Eigen::Vector3d> velocities_w;  // per frame, gravity-aligned world [m/s]
  double scale_rel_sigma = 0.0;     // conditioning: std(scale) / scale
  double condition_number = 0.0;    // of the column-normalized linear system
  double rms_residual = 0.0;        // [m, m/s mixed] of the final solve
  int pairs = 0;
};

// `frames`: time-sorted, >= 3. `imu` covers their span. `T_b_c`: camera in body.
// `initial_gyro_bias`: starting point of the gyro-bias estimate (e.g. the static start's).
AlignmentResult AlignVisualInertial(const std::vector<AlignmentFrame>& frames, const std::vector<ImuSample>& imu,
                                    const SE3& T_b_c, const ImuParams& params, const ViInitOptions& options,
                                    const Eigen::Vector3d& initial_gyro_bias = Eigen::Vector3d::Zero());

}  // namespace dvio
