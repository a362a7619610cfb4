// The factors' option field lists (config/options.h): every member listed, every field
// through a save/load round trip (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include "dvio/factors/imu_params.h"
#include "dvio/factors/relative_pose_factor.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

TEST(OptionsFields, ImuParamsAndRelativePose) {
  testing::ExpectEveryMemberListed<ImuParams>("ImuParams");
  testing::ExpectEveryMemberListed<RelativePoseOptions>("RelativePoseOptions");
  testing::ExpectEveryFieldRoundTrips<ImuParams>();
  testing::ExpectEveryFieldRoundTrips<RelativePoseOptions>();
}

}  // namespace
}  // namespace dvio
