// A procedural textured box room for frontend tests (before and besides synth/): smooth
// sums of sinusoids on the six walls of [-3, 3] x [-2, 2] x [-1, 5] m, ray cast per pixel
// centre, so that images, depths and poses are exact and noise-free.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <random>

#include "dvio/camera/camera_model.h"
#include "dvio/graph/se3.h"

namespace dvio::testing {

class TestRoom {
 public:
  explicit TestRoom(uint32_t seed = 5, double min_wavelength_m = 0.12) {
    std::mt19937 rng(seed);
    // Wavelengths log-uniform in [min, 16 min]: fine detail and coarse structure.
    std::uniform_real_distribution<double> phase(0, 2 * M_PI), ang(0, M_PI), lwl(0.0, std::log(16.0));
    for (auto& wall : waves_) {
      for (auto& w : wall) {
        const double a = ang(rng), k = 2 * M_PI / (min_wavelength_m * std::exp(lwl(rng)));
        w = {k * std::cos(a), k * std::sin(a), phase(rng)};
      }
    }
  }

  // Intensity (about 128 +- 60) at a world point on wall `wall` (0..5).
  double Texture(int wall, const Eigen::Vector3d& p_w) const {
    const int axis = wall / 2;
    const double u = p_w[(axis + 1) % 3], v = p_w[(axis + 2) % 3];
    double s = 128.0;
    for (const auto& w : waves_[wall]) s += 13.0 * std::sin(w[0] * u + w[1] * v + w[2]);
    return s;
  }

  // Ray cast from the camera centre along bearing b (world frame). Returns the distance and
  // the wall index.
  double Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& b, int* wall) const {
    double best = 1e30;
    for (int axis = 0; axis < 3; ++axis) {
      if (std::abs(b[axis]) < 1e-12) continue;
      const double bound = b[axis] > 0 ? hi_[axis] : lo_[axis];
      const double t = (bound - o[axis]) / b[axis];
      if (t > 0 && t < best) {
        best = t;
        *wall = 2 * axis + (b[axis] > 0 ? 1 : 0);
      }
    }
    return best;
  }

  // Renders a CV_32FC1 image with camera model `cam` at pose T_w_c; depth (optional) gets
  // the camera-frame z of each pixel's surface point.
  cv::Mat Render(const CameraModel& cam, const SE3& T_w_c, cv::Mat* depth = nullptr) const {
    cv::Mat img(cam.height(), cam.width(), CV_32F);
    if (depth) depth->create(cam.height(), cam.width(), CV_32F);
    const Eigen::Matrix3d R = T_w_c.rotation().matrix();
    for (int y = 0; y < cam.height(); ++y) {
      for (int x = 0; x < cam.width(); ++x) {
        Eigen::Vector3d b_c;
        cam.Unproject(Eigen::Vector2d(x, y), &b_c);
        const Eigen::Vector3d b_w = R * b_c;
        int wall = 0;
        const double t = Cast(T_w_c.translation(), b_w, &wall);
        img.at<float>(y, x) = static_cast<float>(Texture(wall, T_w_c.translation() + t * b_w));
        if (depth) depth->at<float>(y, x) = static_cast<float>(t * b_c.z());
      }
    }
    return img;
  }

 private:
  std::array<std::array<std::array<double, 3>, 14>, 6> waves_;
  Eigen::Vector3d lo_{-3.0, -2.0, -1.0}, hi_{3.0, 2.0, 5.0};
};

// EuRoC-like undistorted pinhole (752x480).
inline PinholeCamera TestPinhole() { return PinholeCamera(752, 480, 458.0, 458.0, 375.5, 239.5); }

// A smooth analytic 752x480 image with its exact gradient: (intensity, d/dx, d/dy), the
// sampler interface of EvaluatePhotometricResidual (photometric_residual.h), for the
// Jacobian checks of the photometric residual and the tracker / initializer residuals.
struct AnalyticSampler {
  bool Inside(const Eigen::Vector2d& u, double border) const {
    return u.x() >= border && u.y() >= border && u.x() < 752 - 1 - border && u.y() < 480 - 1 - border;
  }
  Eigen::Vector3d operator()(const Eigen::Vector2d& u) const {
    const double x = u.x(), y = u.y();
    return {100 + 30 * std::sin(0.3 * x + 0.1 * y) + 20 * std::cos(0.05 * x - 0.25 * y),
            30 * 0.3 * std::cos(0.3 * x + 0.1 * y) - 20 * 0.05 * std::sin(0.05 * x - 0.25 * y),
            30 * 0.1 * std::cos(0.3 * x + 0.1 * y) + 20 * 0.25 * std::sin(0.05 * x - 0.25 * y)};
  }
};

}  // namespace dvio::testing
