// camera/reference_cameras.h against the calibration files they restate: EuRoC cam0's
// sensor.yaml (../shared/data/euroc/calibration/cam0_sensor.yaml) loaded through io/ and
// camera_from_calibration.h gives the same model, parameters and T_BS (to 1e-12), and the
// same pixels for the same rays; the downscaled variant keeps pixel centres at integers.
#include <gtest/gtest.h>

#include <cmath>

#include "dvio/camera/camera_from_calibration.h"
#include "dvio/camera/reference_cameras.h"
#include "dvio/io/calibration.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(ReferenceCameras, EurocCam0EqualsItsSensorYaml) {
  DVIO_REQUIRE_DATA(path, "euroc/calibration/cam0_sensor.yaml");
  const CameraCalibration calibration = LoadEurocCameraYaml(path, "cam0");
  const std::unique_ptr<CameraModel> from_file = MakeCameraModel(calibration);
  const std::unique_ptr<CameraModel> reference = MakeEuRoCCam0();
  EXPECT_EQ(reference->Name(), from_file->Name());
  EXPECT_EQ(reference->width(), from_file->width());
  EXPECT_EQ(reference->height(), from_file->height());
  const std::vector<double> a = reference->Parameters(), b = from_file->Parameters();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-12 * std::max(1.0, std::abs(b[i]))) << i;
  EXPECT_LT((EuRoCCam0ToBody().matrix() - calibration.T_b_c.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.1, -0.2, 1.0), Eigen::Vector3d(-0.6, 0.3, 1.5)}) {
    Eigen::Vector2d u_ref, u_file;
    ASSERT_TRUE(reference->Project(p, &u_ref, nullptr));
    ASSERT_TRUE(from_file->Project(p, &u_file, nullptr));
    EXPECT_LT((u_ref - u_file).norm(), 1e-9);
  }
}

TEST(ReferenceCameras, DownscaledEurocCam0KeepsPixelCentres) {
  // A ray through pixel (u, v) at full size goes through ((u + 0.5) / 2 - 0.5, ...) at half.
  const auto full = MakeEuRoCCam0(1), half = MakeEuRoCCam0(2);
  EXPECT_EQ(half->width(), 376);
  EXPECT_EQ(half->height(), 240);
  Eigen::Vector3d bearing;
  ASSERT_TRUE(full->Unproject(Eigen::Vector2d(101.0, 333.0), &bearing, nullptr));
  Eigen::Vector2d u_half;
  ASSERT_TRUE(half->Project(bearing, &u_half, nullptr));
  EXPECT_LT((u_half - Eigen::Vector2d(50.25, 166.25)).norm(), 1e-6);
  EXPECT_THROW(MakeEuRoCCam0(0), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
