// DSO's immature-point trace (TPAMI 2018, sec. IV-D; PAPER.md eq. 16-17): epipolar
// discrete search, sub-pixel Gauss-Newton, inverse-depth interval from the pixel error.
#include "dvio/frontend/immature_point.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "dvio/frontend/pattern_energy.h"

namespace dvio {

const char* ToString(ImmatureStatus status) {
  switch (status) {
    case ImmatureStatus::kUninitialized: return "uninitialized";
    case ImmatureStatus::kGood: return "good";
    case ImmatureStatus::kOutOfBounds: return "out_of_bounds";
    case ImmatureStatus::kOutlier: return "outlier";
    case ImmatureStatus::kSkipped: return "skipped";
    case ImmatureStatus::kBadCondition: return "bad_condition";
  }
  return "unknown";
}

ImmaturePoint::ImmaturePoint(const PyramidLevel& host, const Eigen::Vector2d& pixel) : pixel_(pixel) {
  gradient_outer_.setZero();
  for (int k = 0; k < kPatternSize; ++k) {
    const Eigen::Vector3f s = host.Interpolate(static_cast<float>(pixel.x() + kResidualPattern[k][0]),
                                               static_cast<float>(pixel.y() + kResidualPattern[k][1]));
    host_intensity_[k] = s[0];
    const Eigen::Vector2d g(s[1], s[2]);
    gradient_outer_ += g * g.transpose();
  }
}

double ImmaturePoint::idepth_variance() const {
  if (!has_upper_bound()) return std::numeric_limits<double>::infinity();
  const double s = 0.25 * (idepth_max_ - idepth_min_);
  return s * s;
}

bool ImmaturePoint::ShouldDelete() const {
  return last_status_ == ImmatureStatus::kOutOfBounds || num_outliers_in_row_ >= 2;
}

bool ImmaturePoint::CanActivate(const ImmaturePointOptions& o, double reference_idepth) const {
  if (!has_upper_bound() || num_good_ == 0 || idepth_max_ <= 0.0) return false;
  if (last_status_ == ImmatureStatus::kOutlier || last_status_ == ImmatureStatus::kOutOfBounds) return false;
  const double mid = reference_idepth > 0.0 ? reference_idepth : idepth();
  return quality_ >= o.min_quality && last_pixel_interval_ <= o.max_pixel_interval &&
         (idepth_max_ - idepth_min_) <= o.max_relative_interval * mid;
}

ImmatureTraceGeometry::ImmatureTraceGeometry(const PinholeCamera& cam, const SE3& T_frame_host,
                                             const AffineBrightness& ab) {
  const Eigen::Matrix3d K = cam.K();
  KRKi = K * T_frame_host.rotation().matrix() * K.inverse();
  Kt = K * T_frame_host.translation();
  KRKi2_inverse = KRKi.topLeftCorner<2, 2>().inverse();
  for (int k = 0; k < kPatternSize; ++k) {
    pattern[k] = KRKi.topLeftCorner<2, 2>() * Eigen::Vector2d(kResidualPattern[k][0], kResidualPattern[k][1]);
  }
  ea = std::exp(ab.a);
  b = ab.b;
}

ImmatureStatus ImmaturePoint::TraceOn(const PyramidLevel& frame, const PinholeCamera& cam,
                                      const SE3& T_frame_host, const AffineBrightness& ab,
                                      const ImmaturePointOptions& o) {
  return TraceOn(frame, ImmatureTraceGeometry(cam, T_frame_host, ab), o);
}

ImmatureStatus ImmaturePoint::TraceOn(const PyramidLevel& frame, const ImmatureTraceGeometry& geo,
                                      const ImmaturePointOptions& o) {
  const Eigen::Matrix3d& KRKi = geo.KRKi;
  const Eigen::Vector3d& Kt = geo.Kt;
  const Eigen::Vector3d pr = KRKi * Eigen::Vector3d(pixel_.x(), pixel_.y(), 1.0);
  const double border = o.border;
  auto inside = [&](const Eigen::Vector2d& u) {
    return u.x() > border && u.y() > border && u.x() < frame.width - 1 - border &&
           u.y() < frame.height - 1 - border;
  };
  const Eigen::Vector3d p_min = pr + Kt * idepth_min_;
  if (!(p_min.z() > 0)) return last_status_ = ImmatureStatus::kOutOfBounds;
  const Eigen::Vector2d u_min = p_min.head<2>() / p_min.z();
  if (!inside(u_min)) return last_status_ = ImmatureStatus::kOutOfBounds;

  Eigen::Vector2d u_max;
  if (has_upper_bound()) {
    const Eigen::Vector3d p_max = pr + Kt * idepth_max_;
    u_max = p_max.z() > 0 ? Eigen::Vector2d(p_max.head<2>() / p_max.z()) : u_min;
  } else {
    // Direction of increasing inverse depth, then a fixed search length.
    const Eigen::Vector3d p_near = pr + Kt * (idepth_min_ + 0.01);
    const Eigen::Vector2d d = p_near.head<2>() / p_near.z() - u_min;
    if (d.norm() < 1e-9) return last_status_ = ImmatureStatus::kBadCondition;  // no parallax
    u_max = u_min + o.max_search_px * d.normalized();
  }
  // Clip the far end to the image (points beyond it are not visible anyway).
  Eigen::Vector2d seg = u_max - u_min;
  double dist = seg.norm();
  if (dist < o.slack_px) {
    last_pixel_interval_ = dist;
    return last_status_ = ImmatureStatus::kSkipped;
  }
  const Eigen::Vector2d dir = seg / dist;
  while (dist > 0 && !inside(u_min + dist * dir)) dist -= 0.5;
  if (dist <= 0) return last_status_ = ImmatureStatus::kOutOfBounds;

  // Pixel error bound from the gradient structure along/across the epipolar line.
  const Eigen::Vector2d dir_host = (geo.KRKi2_inverse * dir).normalized();
  const double a_along = dir_host.transpose() * gradient_outer_ * dir_host;
  const Eigen::Vector2d perp(-dir_host.y(), dir_host.x());
  const double b_across = perp.transpose() * gradient_outer_ * perp;
  double err_px = 0.2 + 0.2 * (a_along + b_across) / std::max(a_along, 1e-9);
  if (err_px * o.min_improvement > dist && has_upper_bound()) {
    last_pixel_interval_ = dist;
    return last_status_ = ImmatureStatus::kBadCondition;
  }
  err_px = std::min(err_px, 10.0);

  // Pattern rotated by the homography's linear part.
  const std::array<Eigen::Vector2d, kPatternSize>& pattern = geo.pattern;
  const double ea = geo.ea, kh = o.huber_threshold;
  double pattern_x[kPatternSize], pattern_y[kPatternSize], host_ref[kPatternSize];
  for (int k = 0; k < kPatternSize; ++k) {
    pattern_x[k] = pattern[k].x();
    pattern_y[k] = pattern[k].y();
    host_ref[k] = ea * host_intensity_[k] + geo.b;
  }
  // The search energy (immature.simd = auto): pattern_energy.h's kernel, the 8 pattern pixels
  // as lanes doing the original's operations (Inside with border 0, bilinear intensity as
  // PyramidLevel::InterpolateIntensity, Huber) summed in pattern order: the same bits.
  PatternEnergyArgs batch;
  batch.image = frame.data.empty() ? nullptr : frame.data[0].data();
  batch.width = frame.width;
  batch.height = frame.height;
  batch.ox = pattern_x;
  batch.oy = pattern_y;
  batch.ref = host_ref;
  batch.huber = kh;
  const bool batched = o.simd != SimdMode::kOff;
  auto energy_at = [&](const Eigen::Vector2d& u) {
    if (batched) return PatternHuberEnergy(batch, u.x(), u.y());
    double e = 0.0;
    for (int k = 0; k < kPatternSize; ++k) {
      const Eigen::Vector2d p = u + pattern[k];
      if (!frame.Inside(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f)) return 1e10;
      const double r = frame.InterpolateIntensity(static_cast<float>(p.x()), static_cast<float>(p.y())) -
                       (ea * host_intensity_[k] + geo.b);
      const double ar = std::abs(r);
      e += ar <= kh ? r * r : kh * (2 * ar - kh);
    }
    return e;
  };
  const int steps = std::min(100, static_cast<int>(1.9999 + dist / o.step_px));
  std::array<double, 100> energies{};  // steps <= 100: no allocation per trace
  if (batched) {  // the same centres and energies, the kernel called once for all of them
    PatternHuberEnergiesOnLine(batch, u_min.x(), u_min.y(), dir.x(), dir.y(), o.step_px, dist, steps, energies.data());
  } else {
    for (int i = 0; i < steps; ++i) energies[i] = energy_at(u_min + std::min(i * o.step_px, dist) * dir);
  }
  int best = 0;
  for (int i = 0; i < steps; ++i) {
    if (energies[i] < energies[best]) best = i;
  }
  double second = 1e10;
  for (int i = 0; i < steps; ++i) {
    if (std::abs(i - best) > 2) second = std::min(second, energies[i]);
  }
  double best_energy = energies[best];
  quality_ = second / std::max(best_energy, 1e-6);

  // Sub-pixel Gauss-Newton along the line: parameter s (pixels from u_min).
  double s = std::min(best * o.step_px, dist);
  for (int it = 0; it < o.gn_iterations; ++it) {
    double H = 0.0, g = 0.0, e = 0.0;
    const Eigen::Vector2d u = u_min + s * dir;
    bool ok = true;
    if (batched) {
      // The same samples from the pattern kernel (Interpolate's bits), then the same sums.
      float v[kPatternSize][4];
      ok = PatternSamples(batch, u.x(), u.y(), v);
      for (int k = 0; k < kPatternSize && ok; ++k) {
        const double r = v[k][0] - (ea * host_intensity_[k] + geo.b);
        const double ar = std::abs(r);
        const double w = ar <= kh ? 1.0 : kh / ar;
        const double j = v[k][1] * dir.x() + v[k][2] * dir.y();
        H += w * j * j;
        g += w * r * j;
        e += ar <= kh ? r * r : kh * (2 * ar - kh);
      }
    }
    for (int k = 0; k < kPatternSize && ok && !batched; ++k) {
      const Eigen::Vector2d p = u + pattern[k];
      if (!frame.Inside(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f)) {
        ok = false;
        break;
      }
      const Eigen::Vector3f v = frame.Interpolate(static_cast<float>(p.x()), static_cast<float>(p.y()));
      const double r = v[0] - (ea * host_intensity_[k] + geo.b);
      const double ar = std::abs(r);
      const double w = ar <= kh ? 1.0 : kh / ar;
      const double j = v[1] * dir.x() + v[2] * dir.y();
      H += w * j * j;
      g += w * r * j;
      e += ar <= kh ? r * r : kh * (2 * ar - kh);
    }
    if (!ok || H < 1e-9) break;
    const double step = std::clamp(-g / H, -0.5, 0.5);
    const double s_new = std::clamp(s + step, 0.0, dist);
    const double e_new = energy_at(u_min + s_new * dir);
    if (e_new > e) break;
    s = s_new;
    best_energy = e_new;
    if (std::abs(step) < 1e-3) break;
  }

  if (best_energy > o.outlier_energy) {
    ++num_outliers_in_row_;
    return last_status_ = ImmatureStatus::kOutlier;
  }
  num_outliers_in_row_ = 0;

  // Interval: inverse depths of u_best -+ err_px along the line. From
  // u = (pr + Kt rho)_xy / (pr + Kt rho)_z solved for rho along the better-conditioned axis.
  const Eigen::Vector2d u_best = u_min + s * dir;
  auto idepth_of = [&](const Eigen::Vector2d& u) {
    if (std::abs(dir.x()) > std::abs(dir.y())) {
      return (pr.z() * u.x() - pr.x()) / (Kt.x() - Kt.z() * u.x());
    }
    return (pr.z() * u.y() - pr.y()) / (Kt.y() - Kt.z() * u.y());
  };
  double i0 = idepth_of(u_best - err_px * dir), i1 = idepth_of(u_best + err_px * dir);
  if (i0 > i1) std::swap(i0, i1);
  if (!std::isfinite(i0) || !std::isfinite(i1)) return last_status_ = ImmatureStatus::kBadCondition;
  idepth_min_ = std::max(0.0, i0);
  idepth_max_ = std::max(idepth_min_, i1);
  last_pixel_interval_ = 2.0 * err_px;
  ++num_good_;
  return last_status_ = ImmatureStatus::kGood;
}

}  // namespace dvio
