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

void ImuPreintegration::CheckSample(const ImuSample& s, const int64_t* prev_t_ns, const std::string& source,
                                    long index) const {
  if (!s.gyro_rad_s.allFinite() || !s.accel_m_s2.allFinite()) {
    throw std::invalid_argument(Where(source, index, s.t_ns) + ": non-finite (NaN/inf) IMU value");
  }
  if (prev_t_ns != nullptr) {
    const int64_t prev = *prev_t_ns;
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
  CheckSample(sample, knots_.empty() ? nullptr : &knots_.back().t_ns, "IMU measurement",
              static_cast<long>(knots_.size()));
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
  for (long k = lo; k <= hi; ++k) pim.CheckSample(samples[k], k > lo ? &samples[k - 1].t_ns : nullptr, source, k);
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
  pim.knots_.push_back(interpolate(samples[hi].t_ns == t_j_ns ? hi : hi - 1, t_j_ns));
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
  cov_left_.setZero();
  dRl_dbg_.setZero();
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

// [w]x M, column by column (cross products: cheaper than a 3x3 product).
Eigen::Matrix3d ImuPreintegration::SkewTimes(const Eigen::Vector3d& w, const Eigen::Matrix3d& M) {
  Eigen::Matrix3d out;
  for (int c = 0; c < 3; ++c) out.col(c) = w.cross(M.col(c));
  return out;
}

// One step [t_k, t_k+1] (Forster eq. 37-38, 62-63, 69-70; midpoint form in the header).
// `flatten`: GCC otherwise leaves Eigen's 3x3 kernels as calls in this large function
// (measured 2x slower in benchmarks/imu_bench.cc).
//
// Implementation note (speed, same maths): the rotation block of the covariance and of
// the gyro-bias Jacobian of dR are kept in the frame of t_i ("left" form,
// phi = dR_k theta_k) instead of Forster's frame of t_k. Then A of eq. 62 becomes
// [[I, 0, 0], [-[dR_k a]x dt, I, 0], [-[dR_k a]x dt^2/2, I dt, I]] (skew products only),
// B_g = dR_k+1 Jr dt, and d phi / d b_g <- d phi / d b_g - dR_k+1 Jr dt. covariance() and
// d_R_d_bg() map back to Forster's right form with T = diag(dR^T, I, I), exactly.
__attribute__((flatten)) void ImuPreintegration::Step(const Knot& k0, const Knot& k1) {
  const double dt = 1e-9 * static_cast<double>(k1.t_ns - k0.t_ns);
  const double dt2 = dt * dt;
  const bool midpoint = params_.scheme == ImuIntegrationScheme::kMidpoint;

  const Eigen::Vector3d w = (midpoint ? 0.5 * (k0.gyro + k1.gyro) : k0.gyro) - bias_lin_.gyro;
  Eigen::Matrix3d dR_inc, Jr;
  ExpAndRightJacobian(w * dt, &dR_inc, &Jr);
  const Eigen::Matrix3d R = dR_;  // dR_k
  const Eigen::Matrix3d R_next = R * dR_inc;
  const Eigen::Matrix3d G = R_next * Jr;  // dR_k+1 Jr: gyro noise / bias into phi

  // Bias-corrected specific force in the frame of t_k (a), and dR_k * d a / d b.
  Eigen::Vector3d a;
  Eigen::Matrix3d R_da_dba, R_da_dbg;  // midpoint only (Euler: -dR_k and 0)
  if (midpoint) {
    const Eigen::Vector3d a1 = k1.accel - bias_lin_.accel;
    a = 0.5 * ((k0.accel - bias_lin_.accel) + dR_inc * a1);
    R_da_dba = -0.5 * (R + R_next);
    R_da_dbg.noalias() = (0.5 * dt) * R_next * SkewTimes(a1, Jr);
  } else {
    a = k0.accel - bias_lin_.accel;
  }
  const Eigen::Vector3d Ra = R * a;  // dR_k a; A's (v, phi) block is X = -dt [Ra]x

  // Bias Jacobians (appendix B, eq. 69-70; p before v before R: each uses the old values).
  const Eigen::Matrix3d XL = -dt * SkewTimes(Ra, dRl_dbg_);  // X * d phi / d b_g
  if (midpoint) {
    dp_dba_ += dt * dv_dba_ + (0.5 * dt2) * R_da_dba;
    dp_dbg_ += dt * dv_dbg_ + (0.5 * dt) * XL + (0.5 * dt2) * R_da_dbg;
    dv_dba_ += dt * R_da_dba;
    dv_dbg_ += XL + dt * R_da_dbg;
  } else {
    dp_dba_ += dt * dv_dba_ - (0.5 * dt2) * R;
    dp_dbg_ += dt * dv_dbg_ + (0.5 * dt) * XL;
    dv_dba_ -= dt * R;
    dv_dbg_ += XL;
  }
  dRl_dbg_ -= dt * G;

  // Covariance Sigma' = A Sigma A^T + B_g Q_g B_g^T + B_a Q_a B_a^T (eq. 62-63), block-wise,
  // U = A Sigma then Sigma' = U A^T, using M X^T = (X M^T)^T and symmetry.
  {
    using Eigen::Matrix3d;
    Matrix9& P = cov_left_;
    const Matrix3d P00 = P.block<3, 3>(0, 0), P01 = P.block<3, 3>(0, 3), P02 = P.block<3, 3>(0, 6);
    const Matrix3d P11 = P.block<3, 3>(3, 3), P12 = P.block<3, 3>(3, 6), P22 = P.block<3, 3>(6, 6);
    const Matrix3d P10 = P01.transpose(), P20 = P02.transpose(), P21 = P12.transpose();
    const double h = 0.5 * dt;
    const Matrix3d XP00 = -dt * SkewTimes(Ra, P00), XP01 = -dt * SkewTimes(Ra, P01),
                   XP02 = -dt * SkewTimes(Ra, P02);
    const Matrix3d U10 = XP00 + P10, U11 = XP01 + P11, U12 = XP02 + P12;
    const Matrix3d U20 = h * XP00 + dt * P10 + P20, U21 = h * XP01 + dt * P11 + P21,
                   U22 = h * XP02 + dt * P12 + P22;
    const Matrix3d XU10t = -dt * SkewTimes(Ra, U10.transpose());
    const Matrix3d XU20t = -dt * SkewTimes(Ra, U20.transpose());
    Matrix3d S00 = P00;
    const Matrix3d S01 = XP00.transpose() + P01;
    const Matrix3d S02 = h * XP00.transpose() + dt * P01 + P02;
    Matrix3d S11 = XU10t.transpose() + U11;
    Matrix3d S12 = h * XU10t.transpose() + dt * U11 + U12;
    Matrix3d S22 = h * XU20t.transpose() + dt * U21 + U22;
    // sigma_d^2 dt^2 with sigma_d = density / sqrt(dt) (ImuParams::GyroSigma) is density^2 dt.
    const double gd = params_.gyro_noise_density * params_.gyro_noise_inflation;
    const double ad = params_.accel_noise_density * params_.accel_noise_inflation;
    const double qa = ad * ad * dt;
    S00.noalias() += (gd * gd * dt) * G * G.transpose();
    // B_a Q_a B_a^T: dR_k dR_k^T = I, so the accelerometer terms are diagonal.
    S11.diagonal().array() += qa;
    S12.diagonal().array() += h * qa;
    S22.diagonal().array() += h * h * qa;
    if (params_.integration_noise_density > 0.0) {
      S22.diagonal().array() += params_.integration_noise_density * params_.integration_noise_density * dt;
    }
    P.block<3, 3>(0, 0) = S00;
    P.block<3, 3>(0, 3) = S01;
    P.block<3, 3>(3, 0) = S01.transpose();
    P.block<3, 3>(0, 6) = S02;
    P.block<3, 3>(6, 0) = S02.transpose();
    P.block<3, 3>(3, 3) = S11;
    P.block<3, 3>(3, 6) = S12;
    P.block<3, 3>(6, 3) = S12.transpose();
    P.block<3, 3>(6, 6) = S22;
  }

  // Mean (eq. 37-38): p first (uses old v, dR), then v, then R.
  dp_ += dt * dv_ + (0.5 * dt2) * Ra;
  dv_ += dt * Ra;
  dR_ = R_next;

  dt_ += dt;
  t_j_ns_ = k1.t_ns;
}

ImuPreintegration::Matrix9 ImuPreintegration::covariance() const {
  // T Sigma_left T^T, T = diag(dR^T, I, I).
  Matrix9 cov = cov_left_;
  const Eigen::Matrix3d Rt = dR_.transpose();
  cov.block<3, 9>(0, 0) = Rt * cov_left_.block<3, 9>(0, 0);
  cov.block<9, 3>(0, 0) = cov.block<9, 3>(0, 0) * dR_;
  return cov;
}

Eigen::Matrix3d ImuPreintegration::d_R_d_bg() const { return dR_.transpose() * dRl_dbg_; }

SO3 ImuPreintegration::delta_R() const { return SO3::FromMatrix(dR_); }

SO3 ImuPreintegration::CorrectedDeltaR(const ImuBias& bias) const {
  return delta_R() * SO3::Exp(d_R_d_bg() * (bias.gyro - bias_lin_.gyro));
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
