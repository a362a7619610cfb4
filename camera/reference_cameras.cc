#include "dvio/camera/reference_cameras.h"

#include <Eigen/Core>
#include <stdexcept>

namespace dvio {

std::unique_ptr<CameraModel> MakeEuRoCCam0(int downscale) {
  if (downscale < 1) throw std::invalid_argument("MakeEuRoCCam0: downscale must be >= 1");
  const double s = 1.0 / downscale;
  // Pixel centres stay at integers: c_l = (c + 0.5) s - 0.5.
  return std::make_unique<PinholeRadtanCamera>(
      752 / downscale, 480 / downscale, 458.654 * s, 457.296 * s, (367.215 + 0.5) * s - 0.5,
      (248.375 + 0.5) * s - 0.5, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05);
}

std::unique_ptr<CameraModel> MakeTumViLikeCam0(int width, int height) {
  if (width < 16 || height < 16) throw std::invalid_argument("MakeTumViLikeCam0: image must be at least 16x16");
  const double s = width / 512.0;
  return std::make_unique<KannalaBrandtCamera>(
      width, height, 190.97847715128717 * s, 190.9733070521226 * s, (254.93170605935475 + 0.5) * s - 0.5,
      (256.8974428996504 + 0.5) * (height / 512.0) - 0.5, 0.0034823894022493434, 0.0007150348452162257,
      -0.0020532361418706202, 0.00020293673591811182);
}

SE3 EuRoCCam0ToBody() {
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,  //
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,        //
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,    //
      0.0, 0.0, 0.0, 1.0;
  return SE3::FromMatrix(T);
}

}  // namespace dvio
