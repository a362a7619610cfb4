// IMU preintegration (Forster et al. T-RO 2017; equation numbers in imu_preintegration.h).
#include "dvio/factors/imu_preintegration.h"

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

// Coefficients of Exp and Jr (Forster eq. 3, 8) for theta^2 = |phi|^2:
// a = sin(t)/t, b = (1 - cos t)/t^2, c = (t - sin t)/t^3. Below theta^2 = 1/4 (0.5 rad in one
// step, 100 rad/s at 200 Hz) their Taylor series in theta^2, 8 terms: the first omitted
// term is < 0.25^8 / 17! = 4e-20 relative (and c has none of the closed form's cancellation
// at small angles); no sqrt, sincos or division on this path. Above, the closed form.
constexpr double InverseFactorial(int n) {
  double f = 1.0;
  for (int k = 2; k <= n; ++k) f *= k;
  return 1.0 / f;
}
// sum_{n=0..7} (-1)^n x^n / (2n + first)!, Estrin's scheme (x2 = x^2, x4 = x^4).
template <int first>
inline double AlternatingSeries(double x, double x2, double x4) {
  constexpr double k0 = InverseFactorial(first), k1 = -InverseFactorial(first + 2);
  constexpr double k2 = InverseFactorial(first + 4), k3 = -InverseFactorial(first + 6);
  constexpr double k4 = InverseFactorial(first + 8), k5 = -InverseFactorial(first + 10);
  constexpr double k6 = InverseFactorial(first + 12), k7 = -InverseFactorial(first + 14);
  return ((k0 + k1 * x) + x2 * (k2 + k3 * x)) + x4 * ((k4 + k5 * x) + x2 * (k6 + k7 * x));
}
inline void RotationCoefficients(double theta2, double* a, double* b, double* c) {
  if (theta2 < 0.25) {
    const double x2 = theta2 * theta2, x4 = x2 * x2;
    *a = AlternatingSeries<1>(theta2, x2, x4);
    *b = AlternatingSeries<2>(theta2, x2, x4);
    *c = AlternatingSeries<3>(theta2, x2, x4);
  } else {
    const double theta = std::sqrt(theta2);
    const double inv = 1.0 / theta;
    const double s = std::sin(theta), co = std::cos(theta);
    *a = s * inv;
    *b = (1.0 - co) * inv * inv;
    *c = (theta - s) * inv * inv * inv;
  }
}

}  // namespace

void ExpAndRightJacobian(const Eigen::Vector3d& phi, Eigen::Matrix3d* R, Eigen::Matrix3d* Jr) {
  const double theta2 = phi.squaredNorm();
  double a, b, c;
  RotationCoefficients(theta2, &a, &b, &c);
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
  const int64_t gap = knots_.empty() ? 1 : sample.t_ns - knots_.back().t_ns;
  const int64_t max_gap = params_.max_sample_gap_ns;
  if (!(sample.gyro_rad_s.allFinite() && sample.accel_m_s2.allFinite() && gap > 0 &&
        (max_gap <= 0 || gap <= max_gap))) {  // fast path; CheckSample throws the located error
    CheckSample(sample, knots_.empty() ? nullptr : &knots_.back().t_ns, "IMU measurement",
                static_cast<long>(knots_.size()));
  }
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
  // (Inline fast path; CheckSample, which throws the located error, only on a bad sample.)
  const int64_t max_gap = params.max_sample_gap_ns;
  for (long k = lo; k <= hi; ++k) {
    const ImuSample& s = samples[k];
    const int64_t gap = k > lo ? s.t_ns - samples[k - 1].t_ns : 1;
    if (!(s.gyro_rad_s.allFinite() && s.accel_m_s2.allFinite() && gap > 0 && (max_gap <= 0 || gap <= max_gap))) {
      pim.CheckSample(s, k > lo ? &samples[k - 1].t_ns : nullptr, source, k);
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
  P00_.setZero();
  P01_.setZero();
  P02_.setZero();
  P11_.setZero();
  P12_.setZero();
  P22_.setZero();
  have_prev_Ra1_ = false;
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

namespace {

// out = [x]x M, column by column (x cross each column; cheaper than a 3x3 product).
inline void SkewMul(const Eigen::Vector3d& x, const Eigen::Matrix3d& M, Eigen::Matrix3d* out) {
  for (int c = 0; c < 3; ++c) {
    (*out)(0, c) = x(1) * M(2, c) - x(2) * M(1, c);
    (*out)(1, c) = x(2) * M(0, c) - x(0) * M(2, c);
    (*out)(2, c) = x(0) * M(1, c) - x(1) * M(0, c);
  }
}

}  // namespace

// One step [t_k, t_k+1] (Forster eq. 37-38, 62-63, 69-70; midpoint form in the header).
// `flatten`: GCC otherwise leaves Eigen's 3x3 kernels as calls in this large function.
//
// Implementation notes (speed, same maths; tests/factors/imu_preintegration_dense_test.cc
// checks every block against the dense 9x9 A / 9x6 B form to 1e-12):
//  * the rotation block of the covariance and the gyro-bias Jacobian of dR are kept in the
//    frame of t_i ("left" form, phi = dR_k theta_k) instead of Forster's frame of t_k. Then
//    A of eq. 62 is [[I, 0, 0], [X, I, 0], [X dt/2, I dt, I]] with X = -dt [dR_k a]x
//    (cross products only), B_g = dR_k+1 Jr dt, and d phi / d b_g -= dR_k+1 Jr dt.
//    covariance() and d_R_d_bg() map back to Forster's right form with
//    T = diag(dR^T, I, I), exactly;
//  * the covariance is stored as its six upper 3x3 blocks P_rc; Sigma' = A Sigma A^T + Q
//    is expanded block-wise (below), the symmetric diagonal blocks computed on and above
//    the diagonal only; B_g Q_g B_g^T in closed form (rank one plus identity), B_a Q_a B_a^T
//    diagonal;
//  * p-rows as p' = p + dt v + dt/2 (v' - v) (also for the bias Jacobians); midpoint:
//    dR_k (a_k - b_a) is the previous step's dR_k+1 (a_k+1 - b_a), and one skew product of
//    the gyro-bias Jacobian is the previous step's (see below);
//  * Exp/Jr coefficients by their series (RotationCoefficients): no sqrt, sincos, division.
void ImuPreintegration::Step(const Knot& k0, const Knot& k1) {
  if (params_.scheme == ImuIntegrationScheme::kMidpoint) {
    StepImpl<true>(k0, k1);
  } else {
    StepImpl<false>(k0, k1);
  }
}

template <bool midpoint>
__attribute__((flatten)) void ImuPreintegration::StepImpl(const Knot& k0, const Knot& k1) {
  using Eigen::Matrix3d;
  using Eigen::Vector3d;
  const double dt = 1e-9 * static_cast<double>(k1.t_ns - k0.t_ns);
  const double h = 0.5 * dt;

  // dR_k,k+1 = Exp(phi) and dt Jr(phi), phi = w dt (Forster eq. 3, 8), entry by entry.
  const Vector3d w = (midpoint ? 0.5 * (k0.gyro + k1.gyro) : k0.gyro) - bias_lin_.gyro;
  const Vector3d phi = w * dt;
  const double theta2 = phi.squaredNorm();
  double ca, cb, cc;
  RotationCoefficients(theta2, &ca, &cb, &cc);
  Matrix3d dR_inc, Jr_dt;
  {
    const double cb_dt = cb * dt, cc_dt = cc * dt;
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) {
        const double w2 = phi(r) * phi(c) - (r == c ? theta2 : 0.0);  // [phi]x^2
        dR_inc(r, c) = (r == c ? 1.0 : 0.0) + cb * w2;
        Jr_dt(r, c) = (r == c ? dt : 0.0) + cc_dt * w2;
      }
    }
    // + a [phi]x and - b dt [phi]x.
    const double a0 = ca * phi(0), a1 = ca * phi(1), a2 = ca * phi(2);
    const double j0 = cb_dt * phi(0), j1 = cb_dt * phi(1), j2 = cb_dt * phi(2);
    dR_inc(0, 1) -= a2, dR_inc(1, 0) += a2, dR_inc(0, 2) += a1;
    dR_inc(2, 0) -= a1, dR_inc(1, 2) -= a0, dR_inc(2, 1) += a0;
    Jr_dt(0, 1) += j2, Jr_dt(1, 0) -= j2, Jr_dt(0, 2) -= j1;
    Jr_dt(2, 0) += j1, Jr_dt(1, 2) += j0, Jr_dt(2, 1) -= j0;
  }
  const Matrix3d& R = dR_;  // dR_k (dR_ is assigned last)
  Matrix3d R_next, G_dt;
  R_next.noalias() = R * dR_inc;
  G_dt.noalias() = R_next * Jr_dt;  // dR_k+1 Jr dt: gyro noise / bias into phi

  // Bias-corrected specific force rotated to t_i: Ra = dR_k a.
  Vector3d Ra, Ra0, Ra1;
  const bool have_prev = have_prev_Ra1_;
  if constexpr (midpoint) {
    Ra1.noalias() = R_next * (k1.accel - bias_lin_.accel);
    Ra0 = have_prev ? prev_Ra1_ : Vector3d(R * (k0.accel - bias_lin_.accel));
    Ra = 0.5 * (Ra0 + Ra1);
    prev_Ra1_ = Ra1;
    have_prev_Ra1_ = true;
  } else {
    Ra.noalias() = R * (k0.accel - bias_lin_.accel);
  }
  const Vector3d x = -dt * Ra;  // X = [x]x

  // Bias Jacobians (appendix B, eq. 69-70): v-row increments, then p with the old v.
  {
    Matrix3d inc_g, inc_a;
    if constexpr (midpoint) {
      // X d phi / d b_g + dt dR_k d a / d b_g = X dphi_k + [h Ra1]x dR_k+1 Jr dt, Ra1 =
      // dR_k+1 (a_k+1 - b_a); with X = -h [Ra0 + Ra1]x and dR_k+1 Jr dt = dphi_k - dphi_k+1
      // (dphi = d phi / d b_g) this is -h ([Ra0]x dphi_k + [Ra1]x dphi_k+1), and
      // [Ra1]x dphi_k+1 is the next step's [Ra0]x dphi_k: one skew product per step.
      Matrix3d C0, C1;
      if (have_prev) {
        C0 = prev_Ra1_x_dphi_;
      } else {
        SkewMul(Ra0, dRl_dbg_, &C0);
      }
      dRl_dbg_ -= G_dt;
      SkewMul(Ra1, dRl_dbg_, &C1);
      prev_Ra1_x_dphi_ = C1;
      inc_g = -h * (C0 + C1);
      inc_a = -h * (R + R_next);  // dt dR_k d a / d b_a
    } else {
      SkewMul(x, dRl_dbg_, &inc_g);  // X d phi / d b_g
      dRl_dbg_ -= G_dt;
      inc_a = -dt * R;
    }
    dp_dbg_ += dt * dv_dbg_ + h * inc_g;
    dv_dbg_ += inc_g;
    dp_dba_ += dt * dv_dba_ + h * inc_a;
    dv_dba_ += inc_a;
  }

  // Covariance (eq. 63) block-wise, U = A Sigma, Sigma' = U A^T, with Y_c = X P_0c, h = dt/2:
  //   S00 = P00 + Q_g            S01 = P01 + Y0^T           S02 = P02 + h Y0^T + dt P01
  //   S11 = P11 + Y1 + (X S01)^T
  // and, as p' = w + h v' with w = p + h v, T = cov(v', w) = Y2 + P12 + h (Y1 + P11):
  //   S12 = T + h S11   S22 = P22 + h (P12 + P12^T + T + T^T) + h^2 (P11 + S11).
  // S11 and S22 are symmetric: computed on and above the diagonal. Then the accelerometer
  // (B_a Q_a B_a^T, diagonal since dR_k dR_k^T = I) and integration noise on the diagonals.
  {
    const double gd = params_.gyro_noise_density * params_.gyro_noise_inflation;
    const double ad = params_.accel_noise_density * params_.accel_noise_inflation;
    // sigma_d^2 dt^2 with sigma_d = density / sqrt(dt) (ImuParams::GyroSigma) is density^2 dt.
    const double qg = gd * gd * dt, qa = ad * ad * dt;
    const double qi = params_.integration_noise_density * params_.integration_noise_density * dt;

    Matrix3d Y0, Y1, Y2, Z, T, S11;
    SkewMul(x, P00_, &Y0);
    SkewMul(x, P01_, &Y1);
    SkewMul(x, P02_, &Y2);
    P02_ += h * Y0.transpose() + dt * P01_;
    P01_ += Y0.transpose();
    SkewMul(x, P01_, &Z);
    T = Y2 + P12_ + h * (Y1 + P11_);
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r <= c; ++r) {
        S11(r, c) = P11_(r, c) + Y1(r, c) + Z(c, r);
        P22_(r, c) += h * (P12_(r, c) + P12_(c, r) + T(r, c) + T(c, r)) + (h * h) * (P11_(r, c) + S11(r, c));
      }
    }
    S11(1, 0) = S11(0, 1), S11(2, 0) = S11(0, 2), S11(2, 1) = S11(1, 2);
    P12_ = T + h * S11;
    P11_ = S11;

    // B_g Q_g B_g^T = gd^2 dt G G^T with G = dR_k+1 Jr. Closed form: [phi]x and [phi]x^2
    // commute and [phi]x^3 = -theta^2 [phi]x, so Jr Jr^T = I + k [phi]x^2 with
    // k = 2c - b^2 - c^2 theta^2, and dR_k+1 [phi]x^2 dR_k+1^T = u u^T - theta^2 I with
    // u = dR_k+1 phi = dR_k phi.
    const Vector3d u = R * phi;
    const double qk = qg * (2.0 * cc - cb * cb - cc * cc * theta2);
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r <= c; ++r) P00_(r, c) += qk * u(r) * u(c);
    }
    for (int d = 0; d < 3; ++d) {
      P00_(d, d) += qg - qk * theta2;
      P11_(d, d) += qa;
      P12_(d, d) += h * qa;
      P22_(d, d) += h * h * qa + qi;
    }
    P00_(1, 0) = P00_(0, 1), P00_(2, 0) = P00_(0, 2), P00_(2, 1) = P00_(1, 2);
    P22_(1, 0) = P22_(0, 1), P22_(2, 0) = P22_(0, 2), P22_(2, 1) = P22_(1, 2);
  }

  // Mean (eq. 37-38): p first (uses old v), then v, then R.
  dp_ += dt * dv_ + (h * dt) * Ra;
  dv_ += dt * Ra;
  dR_ = R_next;

  dt_ += dt;
  t_j_ns_ = k1.t_ns;
}

ImuPreintegration::Matrix9 ImuPreintegration::covariance() const {
  // T Sigma_left T^T, T = diag(dR^T, I, I); exactly symmetric (lower blocks mirrored).
  Matrix9 cov;
  const Eigen::Matrix3d Rt = dR_.transpose();
  Eigen::Matrix3d C00 = Rt * P00_ * dR_;
  C00(1, 0) = C00(0, 1), C00(2, 0) = C00(0, 2), C00(2, 1) = C00(1, 2);
  cov.block<3, 3>(0, 0) = C00;
  cov.block<3, 3>(0, 3) = Rt * P01_;
  cov.block<3, 3>(0, 6) = Rt * P02_;
  cov.block<3, 3>(3, 3) = P11_;
  cov.block<3, 3>(3, 6) = P12_;
  cov.block<3, 3>(6, 6) = P22_;
  cov.block<3, 3>(3, 0) = cov.block<3, 3>(0, 3).transpose();
  cov.block<3, 3>(6, 0) = cov.block<3, 3>(0, 6).transpose();
  cov.block<3, 3>(6, 3) = cov.block<3, 3>(3, 6).transpose();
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
