// The frontend's option field lists (config/options.h): every member of every frontend
// Options struct listed, every field through the frontend's save/load
// (frontend/vo_options_yaml.h) (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include "dvio/config/options_yaml.h"
#include "dvio/frontend/vo_options_yaml.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

TEST(OptionsFields, EveryFrontendStruct) {
  testing::ExpectEveryMemberListed<VisualOdometryOptions>("VisualOdometryOptions");
  testing::ExpectEveryMemberListed<PixelSelectorOptions>("PixelSelectorOptions");
  testing::ExpectEveryMemberListed<CoarseTrackerOptions>("CoarseTrackerOptions");
  testing::ExpectEveryMemberListed<ImmaturePointOptions>("ImmaturePointOptions");
  testing::ExpectEveryMemberListed<MonocularInitializerOptions>("MonocularInitializerOptions");
  testing::ExpectEveryMemberListed<KeyframePolicyOptions>("KeyframePolicyOptions");
  testing::ExpectEveryMemberListed<PhotometricBAOptions>("PhotometricBAOptions");
  testing::ExpectEveryMemberListed<TrackingHealthOptions>("TrackingHealthOptions");
  testing::ExpectEveryFieldRoundTrips<VisualOdometryOptions>(
      VisualOdometryOptions(),
      [](const std::string& text) {
        VisualOdometryOptions o;
        ApplyVisualOdometryOptions(ParseYamlText(text, "round_trip.yaml"), "round_trip.yaml", &o);
        return o;
      },
      [](const VisualOdometryOptions& o) { return VisualOdometryOptionsToYaml(o); });
}

}  // namespace
}  // namespace dvio
