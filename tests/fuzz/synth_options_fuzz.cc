// libFuzzer target: the synth sequence options YAML (synth/sequence.h LoadSequenceOptions).
// An accepted file's options, written and loaded again, load without error and are the
// same options.
#include <sstream>

#include "dvio/synth/sequence.h"
#include "tests/fuzz/options_fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  dvio::synth::SequenceOptions o;
  bool accepted = false;
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    dvio::synth::LoadSequenceOptions(in, "synth.yaml", &o);
    accepted = true;
  });
  if (!accepted) return 0;
  const std::string written = dvio::synth::SequenceOptionsYaml(o);
  dvio::synth::SequenceOptions again;
  dvio::fuzz::MustLoad([&] {
    std::istringstream written_in(written);
    dvio::synth::LoadSequenceOptions(written_in, "written.yaml", &again);
  });
  dvio::fuzz::Require(dvio::synth::SequenceOptionsYaml(again) == written, "synth options round trip");
  return 0;
}
