// Tests of camera/camera_model.h: projection and unprojection Jacobians against central
// differences at random points, round trips, invalid-domain handling, distortion Jacobians.
#include "dvio/camera/camera_model.h"

#include <gtest/gtest.h>

#include <functional>
#include <random>

namespace dvio {
namespace {

// EuRoC cam0 (shared/data/README.md).
PinholeRadtanCamera EurocCam0() {
  return PinholeRadtanCamera(752, 480, 458.654, 457.296, 367.215, 248.375, -0.28340811,
                             0.07395907, 0.00019359, 1.76187114e-05);
}
// TUM-VI cam0 equidistant calibration (512x512).
KannalaBrandtCamera TumViCam0() {
  return KannalaBrandtCamera(512, 512, 190.97847715128717, 190.9733070521226,
                             254.93170605935475, 256.8974428996504, 0.0034823894022493434,
                             0.0007150348452162257, -0.0020532361418706202,
                             0.00020293673591811182);
}

template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> NumericJacobian(
    const std::function<Eigen::Matrix<double, Rows, 1>(const Eigen::Matrix<double, Cols, 1>&)>& f,
    const Eigen::Matrix<double, Cols, 1>& x, double h) {
  Eigen::Matrix<double, Rows, Cols> J;
  for (int i = 0; i < Cols; ++i) {
    Eigen::Matrix<double, Cols, 1> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    J.col(i) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

// Random camera-frame points whose normalized coordinates stay within `max_tan`.
std::vector<Eigen::Vector3d> RandomPoints(int n, double max_tan, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tan(-max_tan, max_tan), depth(0.3, 8.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    const double z = depth(rng);
    pts.emplace_back(tan(rng) * z, tan(rng) * z, z);
  }
  return pts;
}

void CheckModel(const CameraModel& cam, double max_tan, int expect_valid_at_least) {
  int valid = 0;
  for (const Eigen::Vector3d& p : RandomPoints(200, max_tan, 7)) {
    Eigen::Vector2d px;
    CameraModel::Matrix23 J;
    if (!cam.Project(p, &px, &J)) continue;
    ++valid;
    const auto proj = [&](const Eigen::Vector3d& q) {
      Eigen::Vector2d u;
      EXPECT_TRUE(cam.Project(q, &u));
      return u;
    };
    const Eigen::Matrix<double, 2, 3> Jn = NumericJacobian<2, 3>(proj, p, 1e-6 * p.norm());
    EXPECT_LT((J - Jn).norm(), 1e-5 * (1.0 + J.norm())) << cam.Name() << " at " << p.transpose()
                                                          << "\n" << J << "\n" << Jn;
    // Round trip.
    Eigen::Vector3d b;
    CameraModel::Matrix32 Jb;
    ASSERT_TRUE(cam.Unproject(px, &b, &Jb)) << cam.Name() << " px " << px.transpose();
    EXPECT_NEAR(b.norm(), 1.0, 1e-12);
    EXPECT_LT((b - p.normalized()).norm(), 1e-9) << cam.Name();
    const auto unproj = [&](const Eigen::Vector2d& u) {
      Eigen::Vector3d bb;
      EXPECT_TRUE(cam.Unproject(u, &bb));
      return bb;
    };
    const Eigen::Matrix<double, 3, 2> Jbn = NumericJacobian<3, 2>(unproj, px, 1e-4);
    EXPECT_LT((Jb - Jbn).norm(), 1e-6 * (1.0 + Jb.norm())) << cam.Name() << "\n" << Jb << "\n"
                                                            << Jbn;
  }
  EXPECT_GE(valid, expect_valid_at_least) << cam.Name();
}

TEST(CameraModelTest, PinholeJacobiansAndRoundTrip) {
  CheckModel(PinholeCamera(752, 480, 458.654, 457.296, 367.215, 248.375), 1.0, 200);
}

TEST(CameraModelTest, RadtanJacobiansAndRoundTrip) {
  CheckModel(EurocCam0(), 0.9, 200);
}

TEST(CameraModelTest, KannalaBrandtJacobiansAndRoundTrip) {
  // tan up to 3 is ~72 degrees off axis.
  CheckModel(TumViCam0(), 3.0, 200);
}

TEST(CameraModelTest, KannalaBrandtBeyondNinetyDegrees) {
  const KannalaBrandtCamera cam = TumViCam0();
  EXPECT_GT(cam.max_theta(), M_PI / 2);
  // A point slightly behind the image plane (theta ~ 95 deg).
  const Eigen::Vector3d p(1.0, 0.2, -0.05);
  Eigen::Vector2d px;
  CameraModel::Matrix23 J;
  ASSERT_TRUE(cam.Project(p, &px, &J));
  Eigen::Vector3d b;
  ASSERT_TRUE(cam.Unproject(px, &b));
  EXPECT_LT((b - p.normalized()).norm(), 1e-9);
  EXPECT_LT(b.z(), 0.0);
  // Exactly on the axis.
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(0, 0, 2), &px, &J));
  EXPECT_NEAR(px.x(), 254.93170605935475, 1e-9);
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0, 0, -2), &px));
}

TEST(CameraModelTest, RadtanDistortionJacobian) {
  const PinholeRadtanCamera cam = EurocCam0();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d m(u(rng), u(rng));
    Eigen::Matrix2d J;
    cam.Distort(m, &J);
    const auto f = [&](const Eigen::Vector2d& q) { return cam.Distort(q); };
    const Eigen::Matrix2d Jn = NumericJacobian<2, 2>(f, m, 1e-6);
    EXPECT_LT((J - Jn).norm(), 1e-8);
    Eigen::Vector2d back;
    ASSERT_TRUE(cam.Undistort(cam.Distort(m), &back));
    EXPECT_LT((back - m).norm(), 1e-10);
  }
}

TEST(CameraModelTest, KannalaBrandtThetaDerivative) {
  const KannalaBrandtCamera cam = TumViCam0();
  for (double theta = 0.01; theta < 1.5; theta += 0.1) {
    double d;
    cam.DistortTheta(theta, &d);
    const double dn = (cam.DistortTheta(theta + 1e-6) - cam.DistortTheta(theta - 1e-6)) / 2e-6;
    EXPECT_NEAR(d, dn, 1e-7);
  }
}

TEST(CameraModelTest, EurocCornersUnprojectAndReproject) {
  const PinholeRadtanCamera cam = EurocCam0();
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(751, 0),
                                   Eigen::Vector2d(0, 479), Eigen::Vector2d(751, 479),
                                   Eigen::Vector2d(367.215, 248.375)}) {
    Eigen::Vector3d b;
    ASSERT_TRUE(cam.Unproject(px, &b)) << px.transpose();
    Eigen::Vector2d back;
    ASSERT_TRUE(cam.Project(b * 3.0, &back));
    EXPECT_LT((back - px).norm(), 1e-7);
  }
  EXPECT_TRUE(cam.InImage(Eigen::Vector2d(10, 10), 5));
  EXPECT_FALSE(cam.InImage(Eigen::Vector2d(3, 10), 5));
}

TEST(CameraModelTest, InvalidDomain) {
  const PinholeRadtanCamera cam = EurocCam0();
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0.1, 0.1, -1.0), &px));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0.1, 0.1, 0.0), &px));
  // A radtan model with strong barrel distortion has a finite monotonic range.
  const PinholeRadtanCamera strong(640, 480, 400, 400, 320, 240, -0.5, 0.0, 0.0, 0.0);
  EXPECT_NEAR(strong.max_r2(), 1.0 / 1.5, 1e-12);
  EXPECT_FALSE(strong.Project(Eigen::Vector3d(1.0, 0.0, 1.0), &px));
  EXPECT_TRUE(strong.Project(Eigen::Vector3d(0.5, 0.0, 1.0), &px));
  const PinholeCamera pin(10, 10, 5, 5, 5, 5);
  EXPECT_FALSE(pin.Project(Eigen::Vector3d(0, 0, -1), &px));
}

TEST(CameraModelTest, FactoryAndLevels) {
  auto cam = MakeCameraModel("pinhole-radtan", 752, 480,
                             {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                              0.00019359, 1.76187114e-05});
  EXPECT_EQ(cam->Name(), "pinhole-radtan");
  EXPECT_EQ(cam->Parameters().size(), 8u);
  EXPECT_THROW(MakeCameraModel("pinhole", 752, 480, {1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(MakeCameraModel("omni", 752, 480, {1, 2, 3, 4}), std::invalid_argument);
  const PinholeCamera pin(640, 480, 400, 400, 319.5, 239.5);
  const PinholeCamera l1 = pin.AtLevel(1);
  EXPECT_EQ(l1.width(), 320);
  EXPECT_DOUBLE_EQ(l1.fx(), 200.0);
  EXPECT_DOUBLE_EQ(l1.cx(), 159.5);  // image centre stays the centre
}

}  // namespace
}  // namespace dvio
