// Real-data checks of IMU preintegration against ground truth with velocity and biases
// (EuRoC ASL gt csv, vicon2gt): how well the propagated covariance (Forster et al. T-RO
// 2017, eq. 63) describes the actual preintegration error, and the dead-reckoning drift.
//
// Consistency: for every ground-truth state k with a state k+n at the window length, the
// ImuFactor residual (eq. 45) at the two ground-truth states with the ground-truth bias of
// state k (also the linearization point), whitened by the preintegrated covariance:
// e = S r. Reported per window length: median |e| (for a consistent 9-dof Gaussian the
// median of a chi(9) variable, 2.89), mean NEES |e|^2 (expected 9) and the mean NEES of
// each 3-dof block under its marginal covariance (expected 3 each). The ground truth's own
// errors (Vicon pose noise, the smoothed velocity) enter r too, so short windows are
// pessimistic.
//
// Dead reckoning: from ground-truth state k (pose, velocity, bias held constant), predict
// the state after each horizon with one preintegration (equivalent to integrating the
// strapdown equations) and compare with the ground-truth position there.
#pragma once

#include <string>
#include <vector>

#include "dvio/factors/imu_params.h"
#include "dvio/factors/imu_preintegration.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"

namespace dvio {

struct ImuConsistencyRow {
  double window_s = 0.0;      // requested window length [s]
  double actual_window_s = 0.0;  // mean actual window length [s] (ground-truth spacing)
  int count = 0;              // windows evaluated
  double median_whitened_norm = 0.0;  // median |S r| [-]
  double mean_nees = 0.0;             // mean |S r|^2 [-] (9 if consistent)
  double mean_nees_rotation = 0.0;    // r_R^T Sigma_RR^-1 r_R (3 if consistent)
  double mean_nees_velocity = 0.0;
  double mean_nees_position = 0.0;
  double median_rotation_error_deg = 0.0;  // median |r_R| [deg]
  double median_velocity_error_m_s = 0.0;  // median |r_v| [m/s]
  double median_position_error_m = 0.0;    // median |r_p| [m]
};

struct DeadReckoningRow {
  double horizon_s = 0.0;
  int count = 0;
  double mean_position_error_m = 0.0;
  double median_position_error_m = 0.0;
  double max_position_error_m = 0.0;
  double median_rotation_error_deg = 0.0;
};

struct ImuEvaluationOptions {
  std::vector<double> windows_s = {0.05, 0.1, 0.5, 1.0};  // consistency window lengths [s]
  std::vector<double> horizons_s = {1.0, 2.0, 5.0};       // dead-reckoning horizons [s]
  double dead_reckoning_stride_s = 1.0;  // spacing of dead-reckoning start states [s]
  int consistency_stride = 1;            // use every n-th ground-truth state as a window start
};

// Ground truth must carry velocity and biases (throws std::invalid_argument otherwise).
std::vector<ImuConsistencyRow> EvaluateImuConsistency(const std::vector<ImuSample>& imu,
                                                      const Trajectory& gt, const ImuParams& params,
                                                      const ImuEvaluationOptions& options = {});
std::vector<DeadReckoningRow> EvaluateDeadReckoning(const std::vector<ImuSample>& imu, const Trajectory& gt,
                                                    const ImuParams& params,
                                                    const ImuEvaluationOptions& options = {});

// Markdown tables of the rows (for reports).
std::string FormatConsistencyTable(const std::vector<ImuConsistencyRow>& rows);
std::string FormatDeadReckoningTable(const std::vector<DeadReckoningRow>& rows);

// NavState of a ground-truth state; velocity by central differences of the neighbouring
// positions if the source has none (TUM / ASL pose).
NavState GroundTruthNavState(const Trajectory& gt, size_t index);
ImuBias GroundTruthBias(const TrajectoryState& s);  // zero where the source has none

}  // namespace dvio
