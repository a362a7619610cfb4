// Replay of real IMU data with a simulated dense-tracking frontend (issue 6,
// `dvio backend-replay`): frames at camera rate are taken from the ground truth; each frame's
// relative pose to the backend's reference keyframe is the ground-truth CAMERA relative pose
// (through T_b_c) perturbed in dvio's tangent convention,
//     T_hat_ref_cur = T_ref_cur_gt.Retract(delta),  delta ~ N(0, diag(sr^2 I3, st^2 I3)),
// with information diag(1/sr^2 I3, 1/st^2 I3) (exactly the simulated noise: the tracker's
// Hessian of a perfectly modelled tracker); the real IMU stream feeds the IMU factors.
//
// Also: a synthetic scenario (smooth analytic trajectory, IMU simulated with the EuRoC
// noise model, white noise + bias random walk) for the Monte-Carlo consistency study: NEES
// of the final window state against chi-square bounds (Bar-Shalom, Li, Kirubarajan,
// "Estimation with Applications to Tracking and Navigation", 2001, sec. 5.4).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dvio/backend/sliding_window.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"

namespace dvio {

struct ReplayOptions {
  double sigma_t_m = 0.01;  // simulated tracker translation noise [m]
  double sigma_r_rad = 0.5 * 3.14159265358979323846 / 180.0;  // rotation noise [rad]
  double camera_rate_hz = 20.0;  // frames taken from the ground truth [Hz]
  uint64_t seed = 1;             // measurement noise seed
  // Initial biases: false = zero (estimated by the window), true = ground truth's.
  bool init_bias_from_gt = false;
  // Draw the initial state from the backend's first-state prior around the ground truth
  // (needed for a consistent Monte-Carlo run); false: start at the ground truth.
  bool perturb_initial_state = false;
  BackendOptions backend;

  template <typename V>
  void VisitFields(V& v) {
    v("sigma_t_m", sigma_t_m, "m", "simulated tracker translation noise", opt::Above(0));
    v("sigma_r_rad", sigma_r_rad, "rad", "simulated tracker rotation noise (or sigma_r_deg [deg])", opt::Above(0));
    v("camera_rate_hz", camera_rate_hz, "Hz", "frames taken from the ground truth", opt::Above(0));
    v("seed", seed, "", "measurement noise seed");
    v("init_bias_from_gt", init_bias_from_gt, "", "start biases at the ground truth's");
    v("perturb_initial_state", perturb_initial_state, "", "draw the first state from its prior");
    v.Section("backend", backend, "the backend window (backend/sliding_window.h)");
  }
};

struct ReplayFrame {
  BackendState estimate;   // the window's newest state right after its update
  TrajectoryState gt;      // ground truth at the frame
  double update_us = 0.0;  // wall time of AddFrame [us]
};

struct ReplayResult {
  std::vector<ReplayFrame> frames;  // per frame, online estimates
  std::vector<BackendState> batch;  // batch mode: the smoothed states
  std::string batch_report;
  Eigen::MatrixXd final_covariance;  // NewestCovariance() after the last frame
  int front_marginalizations = 0;
  int back_marginalizations = 0;
  int warnings = 0;
};

// Replays `imu` with frames from `gt` (which must carry velocity, or it is differenced from
// positions). Frames are the ground-truth samples inside the IMU's time span, decimated to
// camera_rate_hz. `on_frame` is called after every frame (for flushed output). Throws
// std::invalid_argument for fewer than 3 usable frames.
ReplayResult RunReplay(const std::vector<ImuSample>& imu, const Trajectory& gt,
                       const ReplayOptions& options,
                       const std::function<void(const ReplayFrame&)>& on_frame = nullptr);

// Synthetic scenario for consistency studies: duration_s of smooth 3D motion, IMU at
// 200 Hz with the noise of `imu` (white noise + bias random walk, seeded), ground truth at
// 200 Hz with velocity and biases.
struct SyntheticScenario {
  std::vector<ImuSample> imu;
  Trajectory gt;
};
SyntheticScenario MakeSyntheticScenario(double duration_s, const ImuParams& imu, uint64_t seed);

// Normalized estimation error squared of `estimate` against `truth` with covariance `cov`
// (15x15 [dtheta, dp, dv, db_g, db_a], or 6x6 pose-only); error = estimate.Local(truth).
double StateNees(const BackendState& estimate, const TrajectoryState& truth,
                 const Eigen::MatrixXd& cov);

struct NeesStudy {
  int runs = 0;
  int dim = 0;
  std::vector<double> nees;  // per run
  double mean_nees = 0.0;
  double lower95 = 0.0, upper95 = 0.0;          // two-sided 95% bounds on the MEAN NEES
  double run_lower95 = 0.0, run_upper95 = 0.0;  // chi2(dim) 95% bounds for one run
  double fraction_runs_inside = 0.0;
  double mean_position_error_m = 0.0;
  // The same for sub-blocks of the final state: position (3 dof, unobservable in VIO) and
  // the pose (6 dof, incl. the unobservable yaw), each against its own chi-square bounds.
  double mean_nees_position = 0.0, mean_nees_pose = 0.0;
  double position_lower95 = 0.0, position_upper95 = 0.0;
  double pose_lower95 = 0.0, pose_upper95 = 0.0;
};
// Monte-Carlo NEES of the final state over `runs` independent synthetic scenarios (seeds
// seed0 .. seed0 + runs - 1; both the IMU noise and the measurement noise vary).
NeesStudy RunNeesStudy(int runs, double duration_s, const ReplayOptions& options, uint64_t seed0);

// Chi-square quantile (Wilson-Hilferty approximation, relative error < 1e-3 for k >= 10).
double ChiSquareQuantile(double p, double dof);

}  // namespace dvio
