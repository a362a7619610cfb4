// The backend's option field lists (config/options.h): every member listed, every field
// through the backend's own save/load (backend/options_yaml.h) (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include "dvio/backend/options_yaml.h"
#include "dvio/config/options_yaml.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

TEST(OptionsFields, BackendAndReplay) {
  testing::ExpectEveryMemberListed<BackendOptions>("BackendOptions");
  testing::ExpectEveryMemberListed<ReplayOptions>("ReplayOptions");
  testing::ExpectEveryFieldRoundTrips<BackendOptions>(
      BackendOptions(),
      [](const std::string& text) {
        BackendOptions o;
        ApplyBackendOptions(ParseYamlText(text, "round_trip.yaml"), "round_trip.yaml", &o);
        return o;
      },
      [](const BackendOptions& o) { return BackendOptionsToYaml(o); });
  testing::ExpectEveryFieldRoundTrips<ReplayOptions>(
      ReplayOptions(),
      [](const std::string& text) {
        ReplayOptions o;
        ApplyReplayOptions(ParseYamlText(text, "round_trip.yaml"), "round_trip.yaml", &o);
        return o;
      },
      [](const ReplayOptions& o) { return ReplayOptionsToYaml(o); });
}

}  // namespace
}  // namespace dvio
