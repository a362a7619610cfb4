// IMU preintegration (Forster et al. T-RO 2017; equation numbers in imu_preintegration.h).
#include "factors/imu_preintegration.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dvio {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

std::string Where(const std::string& source, long index, int64_t t_ns) {
  return source + ": sample " + std::to_string(index) + " (t = " + std::to_string(t_ns) + " ns)";
}

}  // namespace

void ExpAndRightJacobian(const Eigen::Vector3d& phi, Eigen::Matrix3d* R, Eigen::Matrix3d* Jr) {
  const double theta2 = phi.squaredNorm();
  double a, b, c;  // sin(t)/t, (1 - cos t)/t^2, (t - sin t)/t^3
  if (theta2 < 1e-8) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
    c = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    const double theta = std::sqrt(theta2);
    const double s = std::sin(theta), co = std::cos(theta);
    a = s / theta;
    b = (1.0 - co) / theta2;
    c = (theta - s) / (theta2 * theta);
  }
  const Eigen::Matrix3d W = Skew(phi);
  const Eigen::Matrix3d W2 = phi * phi.transpose() - theta2 * Eigen::Matrix3d::Identity();
  *R = Eigen::Matrix3d::Identity() + a * W + b * W2;   // Forster eq. 3 (Rodrigues)
  *Jr = Eigen::Matrix3d::Identity() - b * W + c * W2;  // Forster eq. 8
}

ImuPreintegration::ImuPreintegration(const ImuParams& params, const ImuBias& bias_lin)
    : params_(params), bias_lin_(bias_lin) {
  params_.Validate();
}

void ImuPreintegration::CheckSample(const ImuSample& s, const std::string& source, long index) const {
  if (!s.gyro_rad_s.allFinite() || !s.accel_m_s2.allFinite()) {
    throw std::invalid_argument(Where(source, index, s.t_ns) + ": non-finite (NaN/inf) IMU value");
  }
  if (!knots_.empty()) {
    const int64_t prev = knots_.back().t_ns;
    if (s.t_ns <= prev) {
      throw std::invalid_argument(Where(source, index, s.t_ns) + ": timestamp " +
                                  (s.t_ns == prev ? "duplicates" : "is before") +
                                  " the previous one (" + std::to_string(prev) + " ns)");
    }
    if (params_.max_sample_gap_ns > 0 && s.t_ns - prev > params_.max_sample_gap_ns) {
      throw std::invalid_argument(Where(source, index, s.t_ns) + ": gap of " +
                                  std::to_string(s.t_ns - prev) + " ns after " + std::to_string(prev) +
                                  " ns exceeds max_sample_gap_ns = " +
                                  std::to_string(params_.max_sample_gap_ns));
    }
  }
}

void ImuPreintegration::AddMeasurement(const ImuSample& sample) {
  CheckSample(sample, "IMU measurement", static_cast<long>(knots_.size()));
  knots_.push_back({sample.t_ns, sample.gyro_rad_s, sample.accel_m_s2});
  if (knots_.size() == 1) {
    t_i_ns_ = t_j_ns_ = sample.t_ns;
    return;
  }
  Step(knots_[knots_.size() - 2], knots_.back());
}

ImuPreintegration ImuPreintegration::Integrate(const ImuParams& params, const ImuBias& bias_lin,
                                               const std::vector<ImuSample>& samples, int64_t t_i_ns,
                                               int64_t t_j_ns, const std::string& source) {
  if (t_j_ns <= t_i_ns) {
    throw std::invalid_argument(source + ": preintegration interval [" + std::to_string(t_i_ns) + ", " +
                                std::to_string(t_j_ns) + "] ns is empty or reversed");
  }
  auto by_time = [](const ImuSample& s, int64_t t) { return s.t_ns < t; };
  // First sample at or after t_i, and first at or after t_j.
  const auto it_i = std::lower_bound(samples.begin(), samples.end(), t_i_ns, by_time);
  const auto it_j = std::lower_bound(samples.begin(), samples.end(), t_j_ns, by_time);
  if (samples.empty() || it_j == samples.end() ||
      (it_i == samples.begin() && samples.front().t_ns > t_i_ns)) {
    throw std::invalid_argument(
        source + ": samples " +
        (samples.empty() ? std::string("(none)")
                         : "[" + std::to_string(samples.front().t_ns) + ", " +
                               std::to_string(samples.back().t_ns) + "] ns") +
        " do not cover the interval [" + std::to_string(t_i_ns) + ", " + std::to_string(t_j_ns) + "] ns");
  }
  // Range used: [lo, hi] with samples[lo].t <= t_i and samples[hi].t >= t_j.
  const long lo = (it_i->t_ns == t_i_ns) ? it_i - samples.begin() : (it_i - samples.begin()) - 1;
  const long hi = it_j - samples.begin();

  ImuPreintegration pim(params, bias_lin);
  // Validate the used range first (so no partial integral is ever returned).
  {
    ImuPreintegration checker(params, bias_lin);
    for (long k = lo; k <= hi; ++k) {
      checker.CheckSample(samples[k], source, k);
      checker.knots_.push_back({samples[k].t_ns, samples[k].gyro_rad_s, samples[k].accel_m_s2});
    }
  }
  auto interpolate = [&](long k, int64_t t) -> Knot {
    const ImuSample& s0 = samples[k];
    if (s0.t_ns == t) return {t, s0.gyro_rad_s, s0.accel_m_s2};
    const ImuSample& s1 = samples[k + 1];
    const double u = static_cast<double>(t - s0.t_ns) / static_cast<double>(s1.t_ns - s0.t_ns);
    return {t, (1.0 - u) * s0.gyro_rad_s + u * s1.gyro_rad_s, (1.0 - u) * s0.accel_m_s2 + u * s1.accel_m_s2};
  };
  pim.knots_.reserve(hi - lo + 2);
  pim.knots_.push_back(interpolate(lo, t_i_ns));
  for (long k = lo + 1; k < hi; ++k) {
    pim.knots_.push_back({samples[k].t_ns, samples[k].gyro_rad_s, samples[k].accel_m_s2});
  }
  pim.knots_.push_back(interpolate(hi - 1 >= lo ? (samples[hi].t_ns == t_j_ns ? hi : hi - 1) : hi, t_j_ns));
  pim.ResetIntegration();
  for (size_t m = 1; m < pim.knots_.size(); ++m) pim.Step(pim.knots_[m - 1], pim.knots_[m]);
  return pim;
}

void ImuPreintegration::ResetIntegration() {
  t_i_ns_ = t_j_ns_ = knots_.empty() ? 0 : knots_.front().t_ns;
  dt_ = 0.0;
  dR_.setIdentity();
  dv_.setZero();
  dp_.setZero();
  cov_.setZero();
  dR_dbg_.setZero();
  dv_dbg_.setZero();
  dv_dba_.setZero();
  dp_dbg_.setZero();
  dp_dba_.setZero();
}

void ImuPreintegration::Reintegrate(const ImuBias& bias_lin) {
  bias_lin_ = bias_lin;
  ResetIntegration();
  for (size_t m = 1; m < knots_.size(); ++m) Step(knots_[m - 1], knots_[m]);
}

bool ImuPreintegration::BiasPastThreshold(const ImuBias& bias) const {
  return (bias.gyro - bias_lin_.gyro).cwiseAbs().maxCoeff() > params_.reintegrate_gyro_bias_threshold ||
         (bias.accel - bias_lin_.accel).cwiseAbs().maxCoeff() > params_.reintegrate_accel_bias_threshold;
}

bool ImuPreintegration::MaybeReintegrate(const ImuBias& bias) {
  if (!BiasPastThreshold(bias)) return false;
  Reintegrate(bias);
  return true;
}

// One step [t_k, t_k+1] (Forster eq. 37-38, 62-63, 69-70; midpoint form in the header).
void ImuPreintegration::Step(const Knot& k0, const Knot& k1) {
  const double dt = 1e-9 * static_cast<double>(k1.t_ns - k0.t_ns);
  const double dt2 = dt * dt;
  const bool midpoint = params_.scheme == ImuIntegrationScheme::kMidpoint;

  const Eigen::Vector3d w = (midpoint ? 0.5 * (k0.gyro + k1.gyro) : k0.gyro) - bias_lin_.gyro;
  Eigen::Matrix3d dR_inc, Jr;
  ExpAndRightJacobian(w * dt, &dR_inc, &Jr);

  // Bias-corrected specific force in the frame of t_k and its bias derivatives.
  Eigen::Vector3d a;
  Eigen::Matrix3d R_da_dba, R_da_dbg;  // dR_k * d a / d b (only used by the midpoint scheme)
  const Eigen::Matrix3d& R = dR_;
  if (midpoint) {
    const Eigen::Vector3d a1 = k1.accel - bias_lin_.accel;
    const Eigen::Vector3d rotated_a1 = dR_inc * a1;
    a = 0.5 * ((k0.accel - bias_lin_.accel) + rotated_a1);
    R_da_dba.noalias() = -0.5 * (R + R * dR_inc);
    R_da_dbg.noalias() = (0.5 * dt) * (R * (dR_inc * Skew(a1))) * Jr;
  } else {
    a = k0.accel - bias_lin_.accel;
  }

  const Eigen::Matrix3d R_ax = R * Skew(a);  // dR_k [a]x
  const Eigen::Matrix3d X = -dt * R_ax;      // A's (v, theta) block, eq. 62

  // Bias Jacobians (appendix B, eq. 69-70; p before v before R: each uses the old values).
  const Eigen::Matrix3d X_dRdbg = X * dR_dbg_;
  if (midpoint) {
    dp_dba_ += dt * dv_dba_ + (0.5 * dt2) * R_da_dba;
    dp_dbg_ += dt * dv_dbg_ + (0.5 * dt) * X_dRdbg + (0.5 * dt2) * R_da_dbg;
    dv_dba_ += dt * R_da_dba;
    dv_dbg_ += X_dRdbg + dt * R_da_dbg;
  } else {
    dp_dba_ += dt * dv_dba_ - (0.5 * dt2) * R;
    dp_dbg_ += dt * dv_dbg_ + (0.5 * dt) * X_dRdbg;
    dv_dba_ -= dt * R;
    dv_dbg_ += X_dRdbg;
  }
  dR_dbg_ = dR_inc.transpose() * dR_dbg_ - dt * Jr;

  // Covariance Sigma' = A Sigma A^T + B_g Q_g B_g^T + B_a Q_a B_a^T (eq. 62-63), block-wise:
  // A = [[dR_inc^T, 0, 0], [X, I, 0], [X dt/2, I dt, I]], order [theta, v, p].
  {
    using Eigen::Matrix3d;
    const Matrix3d Ar = dR_inc.transpose();
    const auto P = [this](int r, int c) { return cov_.block<3, 3>(3 * r, 3 * c); };
    // U = A Sigma, row blocks.
    Matrix3d U[3][3];
    for (int c = 0; c < 3; ++c) {
      const Matrix3d Ptc = P(0, c);
      const Matrix3d XPtc = X * Ptc;
      U[0][c].noalias() = Ar * Ptc;
      U[1][c] = XPtc + P(1, c);
      U[2][c] = (0.5 * dt) * XPtc + dt * P(1, c) + P(2, c);
    }
    // Sigma' = U A^T (upper blocks, then mirrored).
    Matrix3d S[3][3];
    for (int r = 0; r < 3; ++r) {
      const Matrix3d UX = U[r][0] * X.transpose();
      if (r == 0) S[0][0].noalias() = U[0][0] * Ar.transpose();
      if (r <= 1) S[r][1] = UX + U[r][1];
      S[r][2] = (0.5 * dt) * UX + dt * U[r][1] + U[r][2];
    }
    const double sg = params_.GyroSigma(dt), sa = params_.AccelSigma(dt);
    const double qa = sa * sa * dt2;
    S[0][0] += (sg * sg * dt2) * (Jr * Jr.transpose());
    // B_a Q_a B_a^T: dR_k dR_k^T = I, so the accelerometer terms are diagonal.
    S[1][1].diagonal().array() += qa;
    S[1][2].diagonal().array() += 0.5 * dt * qa;
    S[2][2].diagonal().array() += 0.25 * dt2 * qa;
    if (params_.integration_noise_density > 0.0) {
      S[2][2].diagonal().array() +=
          params_.integration_noise_density * params_.integration_noise_density * dt;
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = r; c < 3; ++c) {
        cov_.block<3, 3>(3 * r, 3 * c) = S[r][c];
        if (c != r) cov_.block<3, 3>(3 * c, 3 * r) = S[r][c].transpose();
      }
    }
  }

  // Mean (eq. 37-38): p first (uses old v, dR), then v, then R.
  const Eigen::Vector3d Ra = R * a;
  dp_ += dt * dv_ + (0.5 * dt2) * Ra;
  dv_ += dt * Ra;
  dR_ = (dR_ * dR_inc).eval();

  dt_ += dt;
  t_j_ns_ = k1.t_ns;
}

SO3 ImuPreintegration::delta_R() const { return SO3::FromMatrix(dR_); }

SO3 ImuPreintegration::CorrectedDeltaR(const ImuBias& bias) const {
  return delta_R() * SO3::Exp(dR_dbg_ * (bias.gyro - bias_lin_.gyro));
}
Eigen::Vector3d ImuPreintegration::CorrectedDeltaV(const ImuBias& bias) const {
  return dv_ + dv_dbg_ * (bias.gyro - bias_lin_.gyro) + dv_dba_ * (bias.accel - bias_lin_.accel);
}
Eigen::Vector3d ImuPreintegration::CorrectedDeltaP(const ImuBias& bias) const {
  return dp_ + dp_dbg_ * (bias.gyro - bias_lin_.gyro) + dp_dba_ * (bias.accel - bias_lin_.accel);
}

NavState ImuPreintegration::Predict(const NavState& s, const ImuBias& bias) const {
  const Eigen::Vector3d& g = params_.gravity_w;
  NavState out;
  out.R_w_b = s.R_w_b * CorrectedDeltaR(bias);
  out.v_w_b = s.v_w_b + g * dt_ + (s.R_w_b * CorrectedDeltaV(bias));
  out.p_w_b = s.p_w_b + s.v_w_b * dt_ + 0.5 * g * dt_ * dt_ + (s.R_w_b * CorrectedDeltaP(bias));
  return out;
}

}  // namespace dvio
