// The system layer's option field lists (config/options.h): every member listed, every field
// through `dvio run --config`'s save/load (vio/system_options_yaml.h)
// (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include <sstream>

#include "dvio/vio/system_options_yaml.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

TEST(OptionsFields, SystemAndViInit) {
  testing::ExpectEveryMemberListed<SystemOptions>("SystemOptions");
  testing::ExpectEveryMemberListed<ViInitOptions>("ViInitOptions");
  SystemOptions vio;
  vio.mode = "vio";
  testing::ExpectEveryFieldRoundTrips<SystemOptions>(
      vio,
      [](const std::string& text) {
        SystemOptions o;
        o.mode = "vio";
        std::istringstream in(text);
        ApplySystemOptions(in, "round_trip.yaml", &o);
        return o;
      },
      [](const SystemOptions& o) { return SystemOptionsToYaml(o); });
}

}  // namespace
}  // namespace dvio
