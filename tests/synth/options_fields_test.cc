// The renderer's option field lists (config/options.h): every member of every synth Options
// struct listed, every field through `dvio synth --config`'s save/load (synth/sequence.h)
// (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include <sstream>

#include "dvio/synth/sequence.h"
#include "tests/support/options_checks.h"

namespace dvio::synth {
namespace {

TEST(OptionsFields, EverySynthStruct) {
  testing::ExpectEveryMemberListed<SequenceOptions>("SequenceOptions");
  testing::ExpectEveryMemberListed<SynthCameraOptions>("SynthCameraOptions");
  testing::ExpectEveryMemberListed<ImuSimOptions>("ImuSimOptions");
  testing::ExpectEveryMemberListed<RenderOptions>("RenderOptions");
  testing::ExpectEveryMemberListed<SceneOptions>("SceneOptions");
  testing::ExpectEveryMemberListed<SplineFitOptions>("SplineFitOptions");
  testing::ExpectEveryMemberListed<ProceduralFlightOptions>("ProceduralFlightOptions");
  testing::ExpectEveryFieldRoundTrips<SequenceOptions>(
      SequenceOptions(),
      [](const std::string& text) {
        SequenceOptions o;
        std::istringstream in(text);
        LoadSequenceOptions(in, "round_trip.yaml", &o);
        return o;
      },
      [](const SequenceOptions& o) { return SequenceOptionsYaml(o); });
  // scene_kind (outside the field list) round-trips too, and sets scene_given.
  SequenceOptions hall;
  hall.scene.kind = SceneKind::kHall;
  std::istringstream in(SequenceOptionsYaml(hall));
  SequenceOptions back;
  LoadSequenceOptions(in, "hall.yaml", &back);
  EXPECT_EQ(back.scene.kind, SceneKind::kHall);
  EXPECT_TRUE(back.scene_given);
}

}  // namespace
}  // namespace dvio::synth
