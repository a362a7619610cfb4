// IMU preintegration on the manifold: Forster, Carlone, Dellaert, Scaramuzza, "On-Manifold
// Preintegration for Real-Time Visual-Inertial Odometry", IEEE T-RO 33(1), 2017.
//
//   * preintegrated measurements dR, dv, dp (eq. 35-38) between t_i and t_j: functions of
//     the IMU samples and the bias linearization point only; gravity and v_i enter the
//     residual (imu_factor.h, eq. 45), NOT these terms (PAPER.md erratum for eq. 7);
//   * the 9x9 covariance of [dtheta, dv, dp] propagated step by step with the A, B
//     matrices of eq. 62-63 (appendix A; rotation block dR_{k,k+1}^T, gyro noise through the
//     right Jacobian; PAPER.md erratum for eq. 8-9), discrete sigma = density / sqrt(dt);
//   * first-order bias-correction Jacobians d(dR, dv, dp)/d(b_g, b_a), recursions of
//     appendix B (eq. 69-70), and the corrected deltas of eq. 44;
//   * re-integration from the stored samples when the bias moves past a threshold
//     (ImuParams::reintegrate_*_threshold);
//   * Euler (eq. 37-38, sample held over its interval) or midpoint integration (the
//     generalisation below), selected by ImuParams::scheme.
//
// One integration step [t_k, t_k+1], dt, for both schemes, in the form of Forster's eq. 37:
//     w    = w_k - b_g                        (Euler)   | (w_k + w_k+1)/2 - b_g   (midpoint)
//     dR_k,k+1 = Exp(w dt)
//     a    = a_k - b_a                        (Euler)   | ((a_k - b_a) + dR_k,k+1 (a_k+1 - b_a))/2
//     dp  += dv dt + 1/2 dR_k a dt^2,  dv += dR_k a dt,  dR = dR_k dR_k,k+1
// The bias Jacobians include d a / d b (exact for both schemes). The covariance of the
// midpoint scheme uses the Euler A, B with its averaged a (one white-noise sample per
// interval; the cross-term of gyro noise through dR_k,k+1 in a is dropped, O(dt^2)).
//
// End intervals: the frame timestamps t_i, t_j rarely coincide with samples; the
// measurement at t_i and t_j is interpolated linearly between the neighbouring samples,
// and the first and last intervals are the partial ones [t_i, t_first), [t_last, t_j].
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dvio/factors/imu_params.h"
#include "dvio/graph/so3.h"
#include "dvio/graph/variables.h"
#include "dvio/factors/imu_sample.h"

namespace dvio {

// A navigation state (body in world): rotation, position, velocity.
struct NavState {
  SO3 R_w_b;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_w_b = Eigen::Vector3d::Zero();
};

class ImuPreintegration {
 public:
  using Matrix9 = Eigen::Matrix<double, 9, 9>;
  using Vector9 = Eigen::Matrix<double, 9, 1>;

  ImuPreintegration(const ImuParams& params, const ImuBias& bias_lin);

  // Preintegrates the samples covering [t_i_ns, t_j_ns] (t_i < t_j) from a time-sorted
  // stream (binary search; the whole stream may be passed). The stream must contain a
  // sample at or before t_i and at or after t_j. Throws std::invalid_argument naming
  // `source`, the sample index and timestamp for: a NaN/inf value, a duplicate or
  // decreasing timestamp, a gap longer than params.max_sample_gap_ns (inside the used
  // range), or missing coverage of [t_i, t_j].
  static ImuPreintegration Integrate(const ImuParams& params, const ImuBias& bias_lin,
                                     const std::vector<ImuSample>& samples, int64_t t_i_ns,
                                     int64_t t_j_ns, const std::string& source = "IMU stream");

  // Streaming use: the first call sets t_i; each further call integrates the interval
  // from the previous measurement to this one. Same checks as Integrate.
  void AddMeasurement(const ImuSample& sample);

  // Re-integrates all stored measurements at a new bias linearization point.
  void Reintegrate(const ImuBias& bias_lin);
  // Re-integrates if `bias` is past the thresholds of ImuParams; returns whether it did.
  bool MaybeReintegrate(const ImuBias& bias);
  bool BiasPastThreshold(const ImuBias& bias) const;

  // Preintegrated quantities at the linearization bias (Forster eq. 35-38).
  double dt() const { return dt_; }                 // t_j - t_i [s]
  int64_t t_i_ns() const { return t_i_ns_; }
  int64_t t_j_ns() const { return t_j_ns_; }
  SO3 delta_R() const;
  const Eigen::Matrix3d& delta_R_matrix() const { return dR_; }
  const Eigen::Vector3d& delta_v() const { return dv_; }
  const Eigen::Vector3d& delta_p() const { return dp_; }
  // Covariance of [dtheta, dv, dp] (eq. 63), this order (computed from the stored form).
  Matrix9 covariance() const;
  const ImuBias& bias_lin() const { return bias_lin_; }
  const ImuParams& params() const { return params_; }
  int num_steps() const { return static_cast<int>(knots_.size()) - 1; }

  // Bias Jacobians (appendix B): dR w.r.t. b_g; dv, dp w.r.t. b_g and b_a.
  Eigen::Matrix3d d_R_d_bg() const;  // computed from the stored (t_i-frame) form
  const Eigen::Matrix3d& d_v_d_bg() const { return dv_dbg_; }
  const Eigen::Matrix3d& d_v_d_ba() const { return dv_dba_; }
  const Eigen::Matrix3d& d_p_d_bg() const { return dp_dbg_; }
  const Eigen::Matrix3d& d_p_d_ba() const { return dp_dba_; }

  // First-order bias correction (eq. 44) at `bias`.
  SO3 CorrectedDeltaR(const ImuBias& bias) const;
  Eigen::Vector3d CorrectedDeltaV(const ImuBias& bias) const;
  Eigen::Vector3d CorrectedDeltaP(const ImuBias& bias) const;

  // State at t_j from the state at t_i (eq. 33 with the corrected deltas), gravity from
  // params().gravity_w.
  NavState Predict(const NavState& state_i, const ImuBias& bias) const;

 private:
  struct Knot {
    int64_t t_ns;
    Eigen::Vector3d gyro;
    Eigen::Vector3d accel;
  };
  void ResetIntegration();
  void Step(const Knot& k0, const Knot& k1);
  template <bool midpoint>
  void StepImpl(const Knot& k0, const Knot& k1);
  void CheckSample(const ImuSample& s, const int64_t* prev_t_ns, const std::string& source, long index) const;

  ImuParams params_;
  ImuBias bias_lin_;
  std::vector<Knot> knots_;  // measurements (interpolated at both ends) that were integrated
  int64_t t_i_ns_ = 0, t_j_ns_ = 0;
  double dt_ = 0.0;
  Eigen::Matrix3d dR_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d dv_ = Eigen::Vector3d::Zero(), dp_ = Eigen::Vector3d::Zero();
  // Covariance and d(rotation)/d b_g with the rotation error in the frame of t_i
  // (phi = dR theta); see Step() in the .cc. Covariance as its upper 3x3 blocks
  // (order [phi, dv, dp]; the diagonal blocks symmetric).
  Eigen::Matrix3d P00_ = Eigen::Matrix3d::Zero(), P01_ = Eigen::Matrix3d::Zero(), P02_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d P11_ = Eigen::Matrix3d::Zero(), P12_ = Eigen::Matrix3d::Zero(), P22_ = Eigen::Matrix3d::Zero();
  // Midpoint: dR_k+1 (a_k+1 - b_a) of the previous step, = dR_k (a_k - b_a) of the next.
  Eigen::Vector3d prev_Ra1_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d prev_Ra1_x_dphi_ = Eigen::Matrix3d::Zero();  // [prev_Ra1_]x d phi / d b_g
  bool have_prev_Ra1_ = false;
  Eigen::Matrix3d dRl_dbg_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dv_dbg_ = Eigen::Matrix3d::Zero(), dv_dba_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dp_dbg_ = Eigen::Matrix3d::Zero(), dp_dba_ = Eigen::Matrix3d::Zero();
};

// Exp(phi) as a matrix and the right Jacobian Jr(phi) (Forster eq. 3, 8), sharing their
// coefficients (Taylor series below |phi| = 0.5, closed form above). Exposed for tests and
// the benchmark.
void ExpAndRightJacobian(const Eigen::Vector3d& phi, Eigen::Matrix3d* R, Eigen::Matrix3d* Jr);

}  // namespace dvio
