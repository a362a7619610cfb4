// The factor-check helper (tests/support/factor_checks.h) reports a wrong Jacobian at the
// calling test's line, naming the factor, and stays silent on a right one.
#include "tests/support/factor_checks.h"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <string>

#include "dvio/graph/factor.h"
#include "dvio/graph/se3.h"

namespace dvio {
namespace {

// r = translation of T (3); with the retraction p <- p + R dp and the tangent order
// [dtheta, dp] (graph/conventions.h) its Jacobian is [0, R]. `wrong` uses the identity for
// the translation block instead (the mistake a newcomer makes).
class TranslationFactor final : public SizedFactor<3, SE3> {
 public:
  TranslationFactor(Key k, bool wrong) : SizedFactor({k}, NoiseModel::Unit(3)), wrong_(wrong) {}
  std::string Name() const override { return wrong_ ? "WrongTranslationFactor" : "TranslationFactor"; }
  Residual Evaluate(const SE3& T, Jacobian<SE3>* J) const override {
    if (J) {
      J->setZero();
      J->rightCols<3>() = wrong_ ? Eigen::Matrix3d::Identity() : T.rotation().matrix();
    }
    return T.translation();
  }

 private:
  bool wrong_;
};

Values Base() {
  Values v;
  v.Insert(Key('x', 0), SE3(SO3::Exp(Eigen::Vector3d(0.4, -0.3, 0.9)), Eigen::Vector3d(1, 2, 3)));
  return v;
}

TEST(FactorChecks, AWrongJacobianIsReportedAtTheCallersLine) {
  const TranslationFactor wrong(Key('x', 0), /*wrong=*/true);
  ::testing::TestPartResultArray results;
  int call_line = 0;
  {
    ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    call_line = __LINE__ + 1;
    testing::ExpectJacobiansOk(wrong, Base(), /*num_points=*/3);
  }
  ASSERT_EQ(results.size(), 3);  // one per point
  for (int i = 0; i < results.size(); ++i) {
    const ::testing::TestPartResult& r = results.GetTestPartResult(i);
    EXPECT_TRUE(r.nonfatally_failed());
    EXPECT_EQ(std::string(r.file_name()), std::string(__FILE__));
    EXPECT_EQ(r.line_number(), call_line);
    EXPECT_NE(std::string(r.message()).find("WrongTranslationFactor"), std::string::npos) << r.message();
  }
}

TEST(FactorChecks, ARightJacobianPasses) {
  const TranslationFactor right(Key('x', 0), /*wrong=*/false);
  EXPECT_LT(testing::ExpectJacobiansOk(right, Base(), 5, 1.0), 1e-6);
}

}  // namespace
}  // namespace dvio
