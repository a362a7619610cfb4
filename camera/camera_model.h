// Camera models: projection of camera-frame points to pixels and back, with Jacobians.
//
// Models (all with the pixel convention "centre of the top-left pixel is (0, 0)", as in
// EuRoC/Kalibr and OpenCV):
//  * PinholeCamera:        u = fx x/z + cx.
//  * PinholeRadtanCamera:  pinhole after radial-tangential (Brown-Conrady, "radtan" in
//                          Kalibr, plumb_bob in ROS) distortion of the normalized point;
//                          EuRoC's cam0/cam1. Unproject inverts the distortion by
//                          Gauss-Newton iteration.
//  * KannalaBrandtCamera:  equidistant fisheye (Kannala and Brandt, TPAMI 2006, eq. 6 with
//                          four coefficients; Kalibr "equidistant", TUM-VI, OpenCV fisheye):
//                          theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 +
//                          k4 theta^8), u = fx theta_d x/r + cx with r = sqrt(x^2 + y^2).
//
// Unproject returns a UNIT BEARING vector (|ray| = 1), never a z = 1 ray, because fisheye
// bearings may reach z <= 0. Use BearingToNormalized() for z = 1 when z > 0.
//
// Project returns false when the point is outside the model's valid domain (behind the
// camera for pinhole models, beyond the monotonic range of the distortion polynomial); it
// does NOT test the image bounds (use InImage for that).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace dvio {

class CameraModel {
 public:
  using Matrix23 = Eigen::Matrix<double, 2, 3>;
  using Matrix32 = Eigen::Matrix<double, 3, 2>;

  CameraModel(int width, int height) : width_(width), height_(height) {}
  virtual ~CameraModel() = default;

  int width() const { return width_; }
  int height() const { return height_; }

  // Model name as in Kalibr: "pinhole", "pinhole-radtan", "pinhole-equi".
  virtual std::string Name() const = 0;
  // Intrinsics in the model's documented order (see each class).
  virtual std::vector<double> Parameters() const = 0;
  virtual std::unique_ptr<CameraModel> Clone() const = 0;

  // pixel = pi(p_c). d_pixel_d_p_c (2x3) is optional. False outside the valid domain
  // (pixel and Jacobian are then unspecified).
  virtual bool Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
                       Matrix23* d_pixel_d_p_c = nullptr) const = 0;

  // Unit bearing b with pi(b) = pixel. d_bearing_d_pixel (3x2) is optional; it is the
  // minimum-norm solution of d_pi_d_p(b) * J = I2 with b^T J = 0 (bearing stays unit).
  // False when the inversion fails or leaves the valid domain.
  virtual bool Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                         Matrix32* d_bearing_d_pixel = nullptr) const = 0;

  // True when pixel lies at least `border` pixels inside the image.
  bool InImage(const Eigen::Vector2d& pixel, double border = 0.0) const {
    return pixel.x() >= border && pixel.y() >= border && pixel.x() <= width_ - 1 - border &&
           pixel.y() <= height_ - 1 - border;
  }

 protected:
  // The unit-bearing Jacobian from the projection Jacobian at the bearing (implicit
  // function theorem; see Unproject).
  static Matrix32 BearingJacobianFromProjection(const Eigen::Vector3d& bearing,
                                                const Matrix23& d_pixel_d_p_c);

 private:
  int width_;
  int height_;
};

// z = 1 ray from a bearing with z > 0.
inline Eigen::Vector3d BearingToNormalized(const Eigen::Vector3d& bearing) {
  return bearing / bearing.z();
}

// Parameters: [fx, fy, cx, cy] in pixels.
class PinholeCamera final : public CameraModel {
 public:
  // Points with z below this (metres, in the camera frame) are invalid.
  static constexpr double kMinDepth = 1e-6;

  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy)
      : CameraModel(width, height), fx_(fx), fy_(fy), cx_(cx), cy_(cy) {}

  std::string Name() const override { return "pinhole"; }
  std::vector<double> Parameters() const override { return {fx_, fy_, cx_, cy_}; }
  std::unique_ptr<CameraModel> Clone() const override;
  bool Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
               Matrix23* d_pixel_d_p_c = nullptr) const override;
  bool Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                 Matrix32* d_bearing_d_pixel = nullptr) const override;

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  // K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
  Eigen::Matrix3d K() const;
  // The same camera at pyramid level `level` (image halved per level, with the pixel
  // centre convention kept: c_l = (c_0 + 0.5) / 2^l - 0.5).
  PinholeCamera AtLevel(int level) const;

 private:
  double fx_, fy_, cx_, cy_;
};

// Parameters: [fu, fv, cu, cv, k1, k2, p1, p2] (EuRoC sensor.yaml order).
// Distortion of the normalized point m = (x/z, y/z), r^2 = |m|^2:
//   d(m) = m (1 + k1 r^2 + k2 r^4) + [2 p1 mx my + p2 (r^2 + 2 mx^2),
//                                     p1 (r^2 + 2 my^2) + 2 p2 mx my].
class PinholeRadtanCamera final : public CameraModel {
 public:
  PinholeRadtanCamera(int width, int height, double fu, double fv, double cu, double cv,
                      double k1, double k2, double p1, double p2);

  std::string Name() const override { return "pinhole-radtan"; }
  std::vector<double> Parameters() const override {
    return {fu_, fv_, cu_, cv_, k1_, k2_, p1_, p2_};
  }
  std::unique_ptr<CameraModel> Clone() const override;
  bool Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
               Matrix23* d_pixel_d_p_c = nullptr) const override;
  bool Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                 Matrix32* d_bearing_d_pixel = nullptr) const override;

  // The distortion d(m) above and its 2x2 Jacobian d_distorted_d_normalized (optional).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized,
                          Eigen::Matrix2d* d_distorted_d_normalized = nullptr) const;
  // Inverse of Distort by Gauss-Newton (at most 30 iterations, tolerance 1e-12); false if
  // it does not converge or leaves the monotonic range.
  bool Undistort(const Eigen::Vector2d& distorted, Eigen::Vector2d* normalized) const;
  // Squared normalized radius beyond which the radial polynomial r (1 + k1 r^2 + k2 r^4)
  // stops increasing (infinity when it never does); Project rejects points beyond it.
  double max_r2() const { return max_r2_; }

 private:
  double fu_, fv_, cu_, cv_, k1_, k2_, p1_, p2_;
  double max_r2_;
};

// Parameters: [fx, fy, cx, cy, k1, k2, k3, k4] (Kalibr "equidistant" order).
class KannalaBrandtCamera final : public CameraModel {
 public:
  KannalaBrandtCamera(int width, int height, double fx, double fy, double cx, double cy,
                      double k1, double k2, double k3, double k4);

  std::string Name() const override { return "pinhole-equi"; }
  std::vector<double> Parameters() const override { return {fx_, fy_, cx_, cy_, k1_, k2_, k3_, k4_}; }
  std::unique_ptr<CameraModel> Clone() const override;
  bool Project(const Eigen::Vector3d& p_c, Eigen::Vector2d* pixel,
               Matrix23* d_pixel_d_p_c = nullptr) const override;
  bool Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing,
                 Matrix32* d_bearing_d_pixel = nullptr) const override;

  // theta_d(theta) and its derivative (optional).
  double DistortTheta(double theta, double* d_theta_d_d_theta = nullptr) const;
  // Largest incidence angle (radians, <= pi) on which theta_d is increasing.
  double max_theta() const { return max_theta_; }

 private:
  double fx_, fy_, cx_, cy_, k1_, k2_, k3_, k4_;
  double max_theta_;
};

// Builds a camera from a Kalibr-style model name ("pinhole", "pinhole-radtan" or "radtan",
// "pinhole-equi" or "equidistant" or "kb4") and its parameters (order as above).
// Throws std::invalid_argument naming the model and the expected parameter count.
std::unique_ptr<CameraModel> MakeCameraModel(const std::string& model, int width, int height,
                                             const std::vector<double>& parameters);

}  // namespace dvio
