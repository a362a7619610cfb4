// Camera models (see camera_model.h): pinhole, pinhole + radial-tangential distortion
// (Brown-Conrady, as calibrated by Kalibr for EuRoC) and Kannala-Brandt equidistant fisheye
// (Kannala and Brandt, TPAMI 2006, eq. 6).
#include "dvio/camera/camera_model.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace dvio {

CameraModel::Matrix32 CameraModel::BearingJacobianFromProjection(
    const Eigen::Vector3d& bearing, const Matrix23& d_pixel_d_p_c) {
  // pi(b(u)) = u and b^T b = 1 give [d_pi_d_p; b^T] * J = [I2; 0].
  Eigen::Matrix3d A;
  A.topRows<2>() = d_pixel_d_p_c;
  A.row(2) = bearing.transpose();
  Eigen::Matrix<double, 3, 2> rhs = Eigen::Matrix<double, 3, 2>::Zero();
  rhs(0, 0) = 1.0;
  rhs(1, 1) = 1.0;
  return A.partialPivLu().solve(rhs);
}

// ---------------------------------------------------------------- PinholeCamera

std::unique_ptr<CameraModel> PinholeCamera::Clone() const {
  return std::make_unique<PinholeCamera>(*this);
}

bool PinholeCamera::Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
                            Matrix23* d_pixel_d_p_c) const {
  if (!(p_c.z() > kMinDepth)) return false;
  const double inv_z = 1.0 / p_c.z();
  const double mx = p_c.x() * inv_z, my = p_c.y() * inv_z;
  *pixel = Eigen::Vector2d(fx_ * mx + cx_, fy_ * my + cy_);
  if (d_pixel_d_p_c) {
    *d_pixel_d_p_c << fx_ * inv_z, 0.0, -fx_ * mx * inv_z,  //
        0.0, fy_ * inv_z, -fy_ * my * inv_z;
  }
  return true;
}

bool PinholeCamera::Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                              Matrix32* d_bearing_d_pixel) const {
  const Eigen::Vector3d ray((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_, 1.0);
  *bearing = ray.normalized();
  if (d_bearing_d_pixel) {
    Matrix23 d_pixel_d_p;
    Eigen::Vector2d unused;
    Project(*bearing, &unused, &d_pixel_d_p);
    *d_bearing_d_pixel = BearingJacobianFromProjection(*bearing, d_pixel_d_p);
  }
  return true;
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx_, 0.0, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0;
  return K;
}

PinholeCamera PinholeCamera::AtLevel(int level) const {
  const double s = std::ldexp(1.0, -level);
  return PinholeCamera(std::max(1, width() >> level), std::max(1, height() >> level), fx_ * s,
                       fy_ * s, (cx_ + 0.5) * s - 0.5, (cy_ + 0.5) * s - 0.5);
}

// ---------------------------------------------------------------- PinholeRadtanCamera

PinholeRadtanCamera::PinholeRadtanCamera(int width, int height, double fu, double fv,
                                         double cu, double cv, double k1, double k2,
                                         double p1, double p2)
    : CameraModel(width, height),
      fu_(fu), fv_(fv), cu_(cu), cv_(cv), k1_(k1), k2_(k2), p1_(p1), p2_(p2) {
  // d/dr [r (1 + k1 r^2 + k2 r^4)] = 1 + 3 k1 s + 5 k2 s^2 with s = r^2: smallest positive
  // root (tangential terms are small and ignored in this bound).
  max_r2_ = std::numeric_limits<double>::infinity();
  const double a = 5.0 * k2, b = 3.0 * k1, c = 1.0;
  if (std::abs(a) < 1e-15) {
    if (b < 0.0) max_r2_ = -c / b;
  } else {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      for (double s : {(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)}) {
        if (s > 0.0 && s < max_r2_) max_r2_ = s;
      }
    }
  }
}

std::unique_ptr<CameraModel> PinholeRadtanCamera::Clone() const {
  return std::make_unique<PinholeRadtanCamera>(*this);
}

Eigen::Vector2d PinholeRadtanCamera::Distort(const Eigen::Vector2d& m,
                                             Eigen::Matrix2d* d_distorted_d_normalized) const {
  const double mx = m.x(), my = m.y();
  const double r2 = mx * mx + my * my;
  const double radial = 1.0 + k1_ * r2 + k2_ * r2 * r2;
  const Eigen::Vector2d d(mx * radial + 2.0 * p1_ * mx * my + p2_ * (r2 + 2.0 * mx * mx),
                          my * radial + p1_ * (r2 + 2.0 * my * my) + 2.0 * p2_ * mx * my);
  if (d_distorted_d_normalized) {
    const double d_radial_d_r2 = k1_ + 2.0 * k2_ * r2;
    const double drx = 2.0 * mx * d_radial_d_r2, dry = 2.0 * my * d_radial_d_r2;
    Eigen::Matrix2d& J = *d_distorted_d_normalized;
    J(0, 0) = radial + mx * drx + 2.0 * p1_ * my + 6.0 * p2_ * mx;
    J(0, 1) = mx * dry + 2.0 * p1_ * mx + 2.0 * p2_ * my;
    J(1, 0) = my * drx + 2.0 * p1_ * mx + 2.0 * p2_ * my;
    J(1, 1) = radial + my * dry + 6.0 * p1_ * my + 2.0 * p2_ * mx;
  }
  return d;
}

bool PinholeRadtanCamera::Undistort(const Eigen::Vector2d& distorted,
                                    Eigen::Vector2d* normalized) const {
  Eigen::Vector2d m = distorted;
  for (int it = 0; it < 30; ++it) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d r = Distort(m, &J) - distorted;
    if (r.squaredNorm() < 1e-24) break;
    const double det = J.determinant();
    if (std::abs(det) < 1e-12) return false;
    m -= J.inverse() * r;
    if (!m.allFinite()) return false;
  }
  if ((Distort(m) - distorted).norm() > 1e-9 || m.squaredNorm() > max_r2_) return false;
  *normalized = m;
  return true;
}

bool PinholeRadtanCamera::Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
                                  Matrix23* d_pixel_d_p_c) const {
  if (!(p_c.z() > PinholeCamera::kMinDepth)) return false;
  const double inv_z = 1.0 / p_c.z();
  const Eigen::Vector2d m(p_c.x() * inv_z, p_c.y() * inv_z);
  if (m.squaredNorm() > max_r2_) return false;
  Eigen::Matrix2d d_d_d_m;
  const Eigen::Vector2d d = Distort(m, d_pixel_d_p_c ? &d_d_d_m : nullptr);
  *pixel = Eigen::Vector2d(fu_ * d.x() + cu_, fv_ * d.y() + cv_);
  if (d_pixel_d_p_c) {
    Matrix23 d_m_d_p;
    d_m_d_p << inv_z, 0.0, -m.x() * inv_z, 0.0, inv_z, -m.y() * inv_z;
    const Eigen::Vector2d f(fu_, fv_);
    *d_pixel_d_p_c = f.asDiagonal() * d_d_d_m * d_m_d_p;
  }
  return true;
}

bool PinholeRadtanCamera::Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                                    Matrix32* d_bearing_d_pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cu_) / fu_, (pixel.y() - cv_) / fv_);
  Eigen::Vector2d m;
  if (!Undistort(distorted, &m)) return false;
  *bearing = Eigen::Vector3d(m.x(), m.y(), 1.0).normalized();
  if (d_bearing_d_pixel) {
    Matrix23 d_pixel_d_p;
    Eigen::Vector2d unused;
    if (!Project(*bearing, &unused, &d_pixel_d_p)) return false;
    *d_bearing_d_pixel = BearingJacobianFromProjection(*bearing, d_pixel_d_p);
  }
  return true;
}

// ---------------------------------------------------------------- KannalaBrandtCamera

KannalaBrandtCamera::KannalaBrandtCamera(int width, int height, double fx, double fy,
                                         double cx, double cy, double k1, double k2,
                                         double k3, double k4)
    : CameraModel(width, height),
      fx_(fx), fy_(fy), cx_(cx), cy_(cy), k1_(k1), k2_(k2), k3_(k3), k4_(k4) {
  // First angle in (0, pi] where d theta_d / d theta <= 0: coarse scan, then bisection.
  max_theta_ = M_PI;
  constexpr int kSteps = 1000;
  double prev = 0.0;
  for (int i = 1; i <= kSteps; ++i) {
    const double theta = M_PI * i / kSteps;
    double deriv;
    DistortTheta(theta, &deriv);
    if (deriv <= 0.0) {
      double lo = prev, hi = theta;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        DistortTheta(mid, &deriv);
        (deriv > 0.0 ? lo : hi) = mid;
      }
      max_theta_ = lo;
      break;
    }
    prev = theta;
  }
}

std::unique_ptr<CameraModel> KannalaBrandtCamera::Clone() const {
  return std::make_unique<KannalaBrandtCamera>(*this);
}

double KannalaBrandtCamera::DistortTheta(double theta, double* d_theta_d_d_theta) const {
  const double t2 = theta * theta;
  const double poly = 1.0 + t2 * (k1_ + t2 * (k2_ + t2 * (k3_ + t2 * k4_)));
  if (d_theta_d_d_theta) {
    *d_theta_d_d_theta = 1.0 + t2 * (3.0 * k1_ + t2 * (5.0 * k2_ + t2 * (7.0 * k3_ + t2 * 9.0 * k4_)));
  }
  return theta * poly;
}

bool KannalaBrandtCamera::Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
                                  Matrix23* d_pixel_d_p_c) const {
  const double x = p_c.x(), y = p_c.y(), z = p_c.z();
  const double r2 = x * x + y * y;
  const double r = std::sqrt(r2);
  if (!(p_c.norm() > 1e-12) || !std::isfinite(r)) return false;
  if (r < 1e-9 * std::abs(z)) {
    // On the optical axis: theta_d / r -> 1 / z (pinhole limit).
    if (z <= 0.0) return false;
    const double inv_z = 1.0 / z;
    *pixel = Eigen::Vector2d(fx_ * x * inv_z + cx_, fy_ * y * inv_z + cy_);
    if (d_pixel_d_p_c) {
      *d_pixel_d_p_c << fx_ * inv_z, 0.0, -fx_ * x * inv_z * inv_z, 0.0, fy_ * inv_z,
          -fy_ * y * inv_z * inv_z;
    }
    return true;
  }
  const double theta = std::atan2(r, z);
  if (theta > max_theta_) return false;
  double d_thd;
  const double theta_d = DistortTheta(theta, &d_thd);
  const double g = theta_d / r;  // pixel offset per unit of (x, y)
  *pixel = Eigen::Vector2d(fx_ * g * x + cx_, fy_ * g * y + cy_);
  if (d_pixel_d_p_c) {
    const double rho2 = r2 + z * z;
    const Eigen::RowVector3d d_theta_d_p(z * x / (r * rho2), z * y / (r * rho2), -r / rho2);
    const Eigen::RowVector3d d_r_d_p(x / r, y / r, 0.0);
    const Eigen::RowVector3d d_g_d_p = (d_thd * d_theta_d_p * r - theta_d * d_r_d_p) / r2;
    d_pixel_d_p_c->row(0) = fx_ * (x * d_g_d_p + Eigen::RowVector3d(g, 0.0, 0.0));
    d_pixel_d_p_c->row(1) = fy_ * (y * d_g_d_p + Eigen::RowVector3d(0.0, g, 0.0));
  }
  return true;
}

bool KannalaBrandtCamera::Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                                    Matrix32* d_bearing_d_pixel) const {
  const double mx = (pixel.x() - cx_) / fx_, my = (pixel.y() - cy_) / fy_;
  const double rd = std::sqrt(mx * mx + my * my);
  if (!std::isfinite(rd)) return false;
  if (rd < 1e-12) {
    *bearing = Eigen::Vector3d(mx, my, 1.0).normalized();
  } else {
    if (rd > DistortTheta(max_theta_)) return false;
    // Newton on theta_d(theta) = rd; theta_d is increasing on [0, max_theta].
    double theta = std::min(rd, max_theta_);
    for (int it = 0; it < 30; ++it) {
      double deriv;
      const double f = DistortTheta(theta, &deriv) - rd;
      if (std::abs(f) < 1e-14) break;
      theta = std::clamp(theta - f / deriv, 0.0, max_theta_);
    }
    if (std::abs(DistortTheta(theta) - rd) > 1e-9) return false;
    const double s = std::sin(theta) / rd;
    *bearing = Eigen::Vector3d(s * mx, s * my, std::cos(theta));
  }
  if (d_bearing_d_pixel) {
    Matrix23 d_pixel_d_p;
    Eigen::Vector2d unused;
    if (!Project(*bearing, &unused, &d_pixel_d_p)) return false;
    *d_bearing_d_pixel = BearingJacobianFromProjection(*bearing, d_pixel_d_p);
  }
  return true;
}

// ---------------------------------------------------------------- factory

std::unique_ptr<CameraModel> MakeCameraModel(const std::string& model, int width, int height,
                                             const std::vector<double>& p) {
  auto require = [&](size_t n) {
    if (p.size() != n) {
      std::ostringstream msg;
      msg << "camera model '" << model << "' needs " << n << " parameters, got " << p.size();
      throw std::invalid_argument(msg.str());
    }
    if (width <= 0 || height <= 0) {
      throw std::invalid_argument("camera model '" + model + "': non-positive image size");
    }
  };
  if (model == "pinhole") {
    require(4);
    return std::make_unique<PinholeCamera>(width, height, p[0], p[1], p[2], p[3]);
  }
  if (model == "pinhole-radtan" || model == "radtan" || model == "radial-tangential") {
    require(8);
    return std::make_unique<PinholeRadtanCamera>(width, height, p[0], p[1], p[2], p[3], p[4],
                                                 p[5], p[6], p[7]);
  }
  if (model == "pinhole-equi" || model == "equidistant" || model == "kb4" ||
      model == "kannala-brandt") {
    require(8);
    return std::make_unique<KannalaBrandtCamera>(width, height, p[0], p[1], p[2], p[3], p[4],
                                                 p[5], p[6], p[7]);
  }
  throw std::invalid_argument("unknown camera model '" + model +
                              "' (expected pinhole, pinhole-radtan or pinhole-equi)");
}

}  // namespace dvio
