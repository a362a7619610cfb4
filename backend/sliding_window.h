// The tightly coupled visual-inertial backend window of PAPER.md (system paragraph and
// eq. 14-15, 18, 19): a small window of body states [T_w_b, v_w, b] (15 error dims each),
// solved by Huber-weighted Gauss-Newton over
//   * IMU preintegration factors + bias random-walk factors between consecutive states
//     (factors/imu_factor.h, Forster et al. T-RO 2017),
//   * dense-tracking relative-pose factors from each frame to its reference keyframe
//     (factors/relative_pose_factor.h),
//   * one marginal prior (factors/marginal_prior_factor.h, solvers/marginalizer.h),
// and bounded by two-way marginalization.
//
// Window layout and policy (the oldest state of the window is always the reference keyframe
// the frontend tracks against; reference_keyframe_id()):
//   capacity = 1 keyframe + num_recent_frames (paper: 1 + 2 = 3 states, 45 unknowns).
//   AddFrame inserts the new state, solves the window of capacity + 1 states, then removes
//   one state:
//     front: the second-newest state, if it is not the keyframe, its tracking was good and
//            it is close to the keyframe:  |p_kf_f| / front_translation_scale_m +
//            |Log(R_kf_f)| / front_rotation_scale_rad < 1  (and the keyframe is younger than
//            max_frames_per_keyframe);
//     back:  otherwise the oldest keyframe; the next-oldest state becomes the keyframe.
//   The removed state's factors become the marginal prior (Schur complement, eq. 19) with
//   first-estimate Jacobians. Per update the cost is bounded: capacity+1 states, a fixed
//   number of Gauss-Newton iterations, one dense (15 (capacity+1))^2 system.
//
// Gauge and gravity: the world frame is gravity-aligned (ImuParams::gravity_w, fixed, not
// estimated); the 4 unobservable directions of VIO (position, yaw) and, without IMU, all 6
// pose directions are fixed by the prior on the first state (Initialize), which the
// marginal prior carries forward. That only works if no factor adds information along
// them, hence the first-estimate Jacobians below. Visual-inertial initialization (gravity
// direction, scale, velocity and biases from the first seconds) is NOT done here:
// Initialize takes them.
//
// Consistency (first-estimate Jacobians, FEJ; Huang, Mourikis, Roumeliotis, "Observability-
// based rules for designing consistent EKF SLAM estimators", IJRR 2010; Leutenegger et al.,
// OKVIS, IJRR 2015; Usenko et al., Basalt, RA-L 2020): once a variable is in a marginal
// prior, EVERY factor on it (IMU, bias random walk, relative pose, the first-state prior,
// the marginal prior itself) takes its Jacobian with respect to that variable at the
// prior's linearization point x0 (its first estimate), the residual at the current
// estimate; variables not in a prior are linearized at the current estimate (each such
// factor enters the window as a FirstEstimateFactor around it, graph/first_estimate_factor.h,
// re-wrapped when the first estimates change; the factor itself is never changed). All Jacobians of a variable then share one point, so the global
// translation and yaw stay in the nullspace of the window's Hessian and only the
// first-state prior informs them. A new marginal prior keeps the x0 of the variables that
// had one (Marginalize's prior_linearization_point). BackendOptions::
// first_estimate_jacobians = false gives the earlier behaviour (only the marginal prior is
// first-estimate) for the ablation.
//
// Degenerate input never produces NaN states: a missing / broken IMU interval (gap, no
// coverage, non-finite sample) is logged and replaced by a weak constant-velocity motion
// prior plus the bias random walk; relative-pose information that is non-finite is dropped
// (logged), one that is not positive definite has its eigenvalues raised to
// min_information_eigenvalue (logged); a frame without measurement gets the motion prior; a
// Gauss-Newton step that is not finite or not a descent is rejected (damped, logged).
//
// batch mode (batch = true): the window runs exactly as usual (same online
// estimates, same keyframe decisions, so the measurements are identical), and every factor
// is also kept in a full-history graph (the original IMU factors, no marginal priors);
// SolveBatch() optimizes the whole history with all factors, plain Gauss-Newton Jacobians
// (no first estimates), starting from each state's last window estimate. (Holding old states
// constant instead of marginalizing them was tried and drifts: it hard-fixes poorly determined
// velocities and biases.)
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dvio/factors/imu_factor.h"
#include "dvio/factors/imu_params.h"
#include "dvio/factors/marginal_prior_factor.h"
#include "dvio/factors/relative_pose_factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/graph/se3_option.h"
#include "dvio/graph/values.h"
#include "dvio/solvers/marginalizer.h"
#include "dvio/factors/imu_sample.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {

struct BackendOptions {
  // Window: regular frames besides the keyframe (paper: 2) [states].
  int num_recent_frames = 2;
  // false: pose-only window, relative-pose factors alone (the --no-imu ablation).
  bool use_imu = true;
  // true: also keep every factor and solve the full history in SolveBatch (--batch).
  bool batch = false;
  // Front-marginalization closeness (see the file comment) [m], [rad].
  double front_translation_scale_m = 0.20;
  double front_rotation_scale_rad = 0.10;
  // > 0: force a new keyframe (back marginalization) once the keyframe is this many frames
  // old (the replay's --kf-every). 0: no limit [frames].
  int max_frames_per_keyframe = 0;
  // true: the caller (the vio System) decides the keyframes: AddFrame never back-
  // marginalizes; over capacity it front-marginalizes the second-newest state (a regular
  // frame: the paper's front marginalization without the closeness test; the keyframe
  // stays), and MarkNewestKeyframe() makes the newest
  // state the keyframe (marginalizing every older state), so the backend's reference
  // keyframe is always the frontend's tracking reference. false: the policy above.
  bool external_keyframes = false;
  // Gauss-Newton per update: at most this many iterations [-]; stop when
  // the max-norm of the step is below step_tolerance [tangent units] or the cost decreased
  // (or the linear model predicts a decrease) by less than relative_cost_tolerance of
  // itself [-]. With first-estimate Jacobians Gauss-Newton converges only linearly to its
  // fixed point: 1e-6 took 5.3 iterations per update (benchmarks/backend_bench.cc), 1e-4
  // takes 3.9 (-20% time) with the same V1_01 / V1_02 ATE and Monte-Carlo NEES (15.18 vs
  // 15.16, position 3.56 vs 3.54); 1e-3 (2.7 iterations) left the final state slightly
  // over-confident (position NEES 3.74 > its 95% bound 3.72).
  int max_iterations = 6;
  double step_tolerance = 1e-6;
  double relative_cost_tolerance = 1e-4;
  // Damping of a step that does not descend (the window's Gauss-Newton runs on the
  // trust-region core, WindowTrustRegionOptions): a step is accepted when the cost does not
  // rise by more than acceptance_slack (relative and absolute) [-]; else it is retried with
  // A = H + lambda (1 + diag H), lambda = initial_damping, then x damping_factor, at most
  // max_damping_attempts times in a row (then: at the minimum if the last step's max-norm
  // is below min_step_max_norm [tangent units], else a warning, estimate kept). After an
  // accepted step lambda /= damping_factor, back to 0 (undamped) below initial_damping.
  int max_damping_attempts = 12;
  double initial_damping = 1e-6;   // [-]
  double damping_factor = 10.0;    // [-]
  double acceptance_slack = 1e-12; // [-]
  double min_step_max_norm = 1e-5; // [tangent units]
  // First-estimate Jacobians for every factor on a marginal-prior variable (see the file
  // comment); false: only the marginal prior is first-estimate (ablation).
  bool first_estimate_jacobians = true;
  // Huber threshold on whitened residuals (PAPER.md eq. 18 corrected) [sigma]; 0 = no kernel.
  double relative_pose_huber = 3.0;
  double imu_huber = 0.0;
  // Relative-pose information = information_scale * tracker Hessian; eigenvalue floor.
  RelativePoseOptions relative_pose;
  // Prior on the first state (the gauge, and the initializer's uncertainty).
  double prior_rotation_sigma_rad = 1e-3;  // [rad]
  double prior_position_sigma_m = 1e-3;    // [m]
  double prior_velocity_sigma_m_s = 0.1;   // [m/s]
  double prior_gyro_bias_sigma = 0.05;     // [rad/s]
  double prior_accel_bias_sigma = 0.2;     // [m/s^2]
  // Weak motion prior used when an IMU interval or a measurement is missing: constant
  // velocity, per second of the interval [rad/sqrt(s)]-like, [m/sqrt(s)], [m/s/sqrt(s)].
  double fallback_rotation_sigma_rad = 0.5;
  double fallback_position_sigma_m = 0.5;
  double fallback_velocity_sigma_m_s = 1.0;
  ImuParams imu;
  SE3 T_b_c;  // camera in body (EuRoC cam0 T_BS)
  // The Schur-complement marginalization's rank tolerances (solvers/marginalizer.h).
  MarginalizerOptions marginalizer;

  // The field list (config/options.h); YAML layout and loaders: backend/options_yaml.h.
  template <typename V>
  void VisitFields(V& v) {
    v("num_recent_frames", num_recent_frames, "states", "regular frames besides the keyframe", opt::Min(1));
    v("use_imu", use_imu, "", "false: pose-only window (--no-imu)");
    v("batch", batch, "", "also keep every factor and solve the full history (--batch)");
    v("front_translation_scale_m", front_translation_scale_m, "m", "front-marginalization closeness", opt::Above(0));
    v("front_rotation_scale_rad", front_rotation_scale_rad, "rad", "front-marginalization closeness", opt::Above(0));
    v("max_frames_per_keyframe", max_frames_per_keyframe, "frames", "force a keyframe this old, 0: no limit",
      opt::Min(0));
    v("external_keyframes", external_keyframes, "", "the caller decides keyframes (the vio System)");
    v("max_iterations", max_iterations, "iterations", "Gauss-Newton iterations per update", opt::Min(1));
    v("step_tolerance", step_tolerance, "tangent units", "stop when the step's max-norm is below", opt::Min(0));
    v("relative_cost_tolerance", relative_cost_tolerance, "-", "stop when the cost decreases less", opt::Min(0));
    v("max_damping_attempts", max_damping_attempts, "attempts", "damped retries of a non-descent step", opt::Min(1));
    v("initial_damping", initial_damping, "-", "first lambda of a retry", opt::Above(0));
    v("damping_factor", damping_factor, "-", "lambda x this per retry, / this per accepted step", opt::Above(1));
    v("acceptance_slack", acceptance_slack, "-", "cost may rise by this (relative + absolute)", opt::Min(0));
    v("min_step_max_norm", min_step_max_norm, "tangent units", "a rejected step below this is the minimum",
      opt::Min(0));
    v("first_estimate_jacobians", first_estimate_jacobians, "",
      "every factor on a marginal-prior variable linearized at its first estimate");
    v("relative_pose_huber", relative_pose_huber, "sigma", "Huber threshold of the tracking factor, 0: none",
      opt::Min(0));
    v("imu_huber", imu_huber, "sigma", "Huber threshold of the IMU factor, 0: none", opt::Min(0));
    v.Section("relative_pose", relative_pose, "the dense-tracking factor's information");
    v("prior_rotation_sigma_rad", prior_rotation_sigma_rad, "rad", "first-state prior", opt::Above(0));
    v("prior_position_sigma_m", prior_position_sigma_m, "m", "first-state prior", opt::Above(0));
    v("prior_velocity_sigma_m_s", prior_velocity_sigma_m_s, "m/s", "first-state prior", opt::Above(0));
    v("prior_gyro_bias_sigma", prior_gyro_bias_sigma, "rad/s", "first-state prior", opt::Above(0));
    v("prior_accel_bias_sigma", prior_accel_bias_sigma, "m/s^2", "first-state prior", opt::Above(0));
    v("fallback_rotation_sigma_rad", fallback_rotation_sigma_rad, "rad/sqrt(s)",
      "constant-velocity prior where an IMU interval or measurement is missing", opt::Above(0));
    v("fallback_position_sigma_m", fallback_position_sigma_m, "m/sqrt(s)", "", opt::Above(0));
    v("fallback_velocity_sigma_m_s", fallback_velocity_sigma_m_s, "m/s/sqrt(s)", "", opt::Above(0));
    v.Section("imu", imu, "IMU preintegration (factors/imu_params.h)");
    v("T_b_c", T_b_c, "m, unit quaternion", "camera in body [tx, ty, tz, qx, qy, qz, qw]");
    v.Section("marginalizer", marginalizer, "Schur-complement marginalization (solvers/marginalizer.h)");
  }
};

// Throws std::invalid_argument naming the option if `options` is not usable.
// (YAML load/save: backend/options_yaml.h.)
void ValidateBackendOptions(const BackendOptions& options);
inline void ValidateOptions(const BackendOptions& options) { ValidateBackendOptions(options); }

// The trust-region core's options that make it the window's Gauss-Newton (above).
TrustRegionOptions WindowTrustRegionOptions(const BackendOptions& options);

// The frontend's dense-tracking output for one frame.
struct RelativePoseMeasurement {
  uint64_t ref_frame_id = 0;  // must be reference_keyframe_id() at AddFrame time
  SE3 T_ref_cur;              // CAMERA pose of the frame in the reference keyframe's camera
  Matrix6d information = Matrix6d::Identity();  // tracker Hessian, [dtheta, dp] tangent
  bool tracking_good = true;
};

struct BackendState {
  uint64_t frame_id = 0;
  int64_t t_ns = 0;
  SE3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  ImuBias bias;
  bool keyframe = false;
};

struct UpdateReport {
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool front_marginalization = false;  // else back (or none while filling)
  bool marginalized = false;
  std::vector<std::string> warnings;  // logged recoveries during this update
};

class SlidingWindowBackend {
 public:
  using WarningSink = std::function<void(const std::string&)>;
  explicit SlidingWindowBackend(BackendOptions options, WarningSink warn = nullptr);

  // The first state (frame id 0), a keyframe, with the prior of the options.
  void Initialize(int64_t t_ns, const SE3& T_w_b, const Eigen::Vector3d& v_w, const ImuBias& bias);

  // A new frame at t_ns > the newest state's time. `imu`: a time-sorted stream covering
  // [t_newest, t_ns] (the whole stream may be passed). Returns the new frame's id.
  // Throws std::invalid_argument (naming the timestamp) if not initialized or t_ns is not
  // increasing, or if measurement->ref_frame_id is not reference_keyframe_id().
  uint64_t AddFrame(int64_t t_ns, const std::vector<ImuSample>& imu,
                    const std::optional<RelativePoseMeasurement>& measurement,
                    UpdateReport* report = nullptr);

  // External keyframes (BackendOptions::external_keyframes): the newest state becomes the
  // reference keyframe; every older state is marginalized (oldest first) into the prior.
  // Throws std::logic_error if not initialized or not in external-keyframe mode.
  void MarkNewestKeyframe(UpdateReport* report = nullptr);
  // The id the next Initialize / AddFrame assigns (default: 0, 1, 2, ...). The vio System
  // sets it to its frame id so both windows use the same ids. Throws std::invalid_argument
  // if `id` is below an id already used.
  void SetNextFrameId(uint64_t id);

  uint64_t reference_keyframe_id() const;
  const BackendState& Newest() const { return states_.back(); }
  // States in the window, oldest (the keyframe) first.
  const std::vector<BackendState>& window() const { return states_; }
  int window_size() const { return static_cast<int>(states_.size()); }
  // Marginal covariance of the newest state from the last solve, 15x15 in the order
  // [dtheta, dp, dv, db_g, db_a] (pose tangent first), or 6x6 without IMU.
  Eigen::MatrixXd NewestCovariance() const;
  // The window's factors as they are linearized (first-estimate wrappers included), oldest first.
  FactorGraph graph() const;
  const Values& values() const { return values_; }

  // Every state ever added with its latest estimate (window mode: frozen when it left).
  const std::vector<BackendState>& history() const { return history_; }
  // Batch mode: optimize every state with every factor; returns the states in time order.
  std::vector<BackendState> SolveBatch(std::string* report = nullptr);

  const BackendOptions& options() const { return options_; }

 private:
  void Warn(const std::string& message, UpdateReport* report);
  // One factor of the window. Factors are immutable and shared (the batch list holds the
  // same objects); first-estimate Jacobians are a FirstEstimateFactor around `factor`, and
  // the factors the window acts on have typed handles (no casts, no key positions).
  struct WindowFactor {
    std::shared_ptr<const Factor> factor;             // as added
    std::shared_ptr<const Factor> linearized;         // `factor` or its FEJ wrapper
    std::shared_ptr<const ImuFactor> imu;             // an IMU factor: re-integrated
    std::shared_ptr<const MarginalPriorFactor> prior; // a marginal prior: its x0 = fej_
  };
  void AddFactor(std::shared_ptr<const Factor> factor);
  void AddImuFactor(std::shared_ptr<const ImuFactor> factor);
  // `factor` as the window linearizes it: wrapped with the first estimates fej_ of its keys
  // (the current estimate for the others) if it has any and FEJ is on, else itself.
  std::shared_ptr<const Factor> Linearized(const std::shared_ptr<const Factor>& factor) const;
  // Re-wraps every factor after fej_ changed (keeps the wrappers that are still current).
  void RelinearizeAtFirstEstimates();
  // True if entry.linearized is what Linearized(entry.factor) would build now.
  bool LinearizedIsCurrent(const WindowFactor& entry) const;
  void AddStateVariables(const BackendState& s);
  std::vector<Key> StateKeys(uint64_t id) const;
  void AppendStateKeys(uint64_t id, std::vector<Key>* keys) const;
  bool AddImuFactors(const BackendState& from, int64_t t_ns, const std::vector<ImuSample>& imu,
                     BackendState* predicted, UpdateReport* report);
  void AddMotionPrior(const BackendState& from, const BackendState& to, UpdateReport* report);
  void Solve(UpdateReport* report);
  void MarginalizeOne(UpdateReport* report);
  // Marginalizes states_[remove]; `front`: a regular frame (the keyframe stays), else the
  // oldest state (the next-oldest becomes the keyframe).
  void MarginalizeState(size_t remove, bool front, UpdateReport* report);
  void RefreshStatesFromValues();

  BackendOptions options_;
  WarningSink warn_;
  std::shared_ptr<const RobustKernel> rel_kernel_, imu_kernel_;
  std::vector<BackendState> states_;                    // the window, oldest (the keyframe) first
  std::vector<BackendState> history_;                   // every state ever added, latest estimate
  std::map<uint64_t, size_t> history_index_;            // frame id -> index in history_
  std::vector<bool> tracking_good_;                     // per state in states_
  std::vector<WindowFactor> factors_;                         // the window's factors
  std::vector<std::shared_ptr<const Factor>> batch_factors_;  // batch mode: every factor ever added
  Values fej_;  // first estimates: the marginal priors' linearization points
  Values values_;
  uint64_t next_id_ = 0;
  int frames_since_keyframe_ = 0;
  // Solve's buffers, kept across frames so that a steady-state update allocates (nearly)
  // nothing: the window's ordering and factors, the dense system and its factorization, the
  // candidate estimates, the trust-region core's vectors and summary.
  struct SolveWorkspace {
    std::vector<Key> ordering;
    std::vector<Key> active;  // `ordering` sorted
    std::vector<std::shared_ptr<const Factor>> factors;
    std::vector<size_t> factor_index;  // into factors_
    DenseLinearSystem sys;
    DenseLinearizeScratch linearize_scratch;
    Eigen::VectorXd rhs;
    Eigen::VectorXd h_dx;
    Eigen::MatrixXd damped;
    Eigen::LDLT<Eigen::MatrixXd> ldlt;
    Values trial[2];
    TrustRegionWorkspace trust_region;
    TrustRegionSummary summary;
  };
  SolveWorkspace solve_;
  // MarginalizeState's buffers, kept across frames.
  struct MarginalizeStateWorkspace {
    std::vector<Key> keys;   // the removed state's
    Values lin;              // the prior's linearization point
    FactorGraph graph;       // the window's factors as linearized (graph())
    MarginalizeWorkspace marginalize;
    std::vector<bool> gone;
    std::vector<WindowFactor> kept;
    std::vector<Key> stale;  // first estimates no prior holds any more
  };
  MarginalizeStateWorkspace marginalize_;
  Eigen::MatrixXd last_H_;  // Hessian of the last solve
  std::vector<Key> last_ordering_;
  std::vector<int> last_dims_;
};

}  // namespace dvio
