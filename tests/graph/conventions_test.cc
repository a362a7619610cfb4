// Each statement of graph/conventions.h, checked numerically.
#include <gtest/gtest.h>

#include <numbers>

#include "dvio/graph/conventions.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/values.h"

namespace dvio {
namespace {

TEST(ConventionsTest, HamiltonQuaternionInEigenOrder) {
  // Hamilton: q = cos(a/2) + sin(a/2) (x i + y j + z k); rotating e_x by +90 deg about z gives e_y.
  const double h = std::sqrt(0.5);
  const Eigen::Quaterniond q(h, 0, 0, h);  // Eigen's constructor takes w first...
  EXPECT_DOUBLE_EQ(q.coeffs()(3), h);      // ...and stores (x, y, z, w).
  EXPECT_LT((SO3(q) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  // Hamilton product i * j = k.
  const Eigen::Quaterniond i(0, 1, 0, 0), j(0, 0, 1, 0);
  EXPECT_DOUBLE_EQ((i * j).z(), 1.0);
}

TEST(ConventionsTest, TransformsComposeByFrameNames) {
  const SE3 T_a_b(SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  const SE3 T_b_c(SO3::Exp(Eigen::Vector3d(-0.3, 0.5, 0.1)), Eigen::Vector3d(-1, 0, 2));
  const Eigen::Vector3d p_c(0.4, -0.2, 1.0);
  const Eigen::Vector3d p_b = T_b_c * p_c;
  EXPECT_LT(((T_a_b * T_b_c) * p_c - T_a_b * p_b).norm(), 1e-14);  // T_a_c = T_a_b T_b_c
  EXPECT_LT((T_a_b.inverse() * (T_a_b * p_b) - p_b).norm(), 1e-14);
  // p_a_b is the origin of b expressed in a.
  EXPECT_LT((T_a_b * Eigen::Vector3d::Zero() - T_a_b.translation()).norm(), 1e-15);
}

TEST(ConventionsTest, RightPerturbationRetraction) {
  const SE3 T(SO3::Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  Eigen::Matrix<double, 6, 1> d;
  d << 0.01, -0.02, 0.03, 0.1, 0.2, 0.3;  // [dtheta, dp]
  const SE3 T2 = T.Retract(d);
  EXPECT_LT((T2.rotation().matrix() -
             T.rotation().matrix() * SO3::Exp(d.head<3>()).matrix()).norm(), 1e-15);
  EXPECT_LT((T2.translation() - (T.translation() + T.rotation() * d.tail<3>())).norm(), 1e-15);
  // The same retraction is what Values uses.
  Values values;
  values.Insert(Key('x', 0), T);
  values.RetractInPlace(Key('x', 0), d.data());
  EXPECT_LT((values.at<SE3>(Key('x', 0)).matrix() - T2.matrix()).norm(), 1e-15);
}

TEST(ConventionsTest, TimeIsIntegerNanoseconds) {
  EXPECT_EQ(SecondsToNs(1.5), 1'500'000'000);
  EXPECT_EQ(SecondsToNs(-0.25), -250'000'000);
  // Why ns: an absolute EuRoC time in double seconds has ~0.2 us resolution, so intervals
  // must be differenced in ns first and converted after.
  const int64_t t0 = 1'403'715'273'262'142'976, t1 = 1'403'715'273'312'143'104;
  EXPECT_DOUBLE_EQ(NsToSeconds(t1 - t0), 0.050000128);
  EXPECT_GT(std::abs((NsToSeconds(t1) - NsToSeconds(t0)) - 0.050000128), 1e-9);
}

}  // namespace
}  // namespace dvio
