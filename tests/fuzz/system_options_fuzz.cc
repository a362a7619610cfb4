// libFuzzer target: the system options YAML of `dvio run --config` (vio/system_options_yaml.h)
// in both modes. An accepted file's options, written and loaded again, load without error
// and are the same options.
#include <sstream>

#include "dvio/vio/system_options_yaml.h"
#include "tests/fuzz/options_fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  for (const char* mode : {"vo", "vio"}) {
    dvio::SystemOptions o;
    o.mode = mode;
    bool accepted = false;
    dvio::fuzz::Try([&] {
      std::istringstream in(text);
      dvio::ApplySystemOptions(in, "system.yaml", &o);
      accepted = true;
    });
    if (!accepted) continue;
    const std::string written = dvio::SystemOptionsToYaml(o);
    dvio::SystemOptions again;
    again.mode = mode;
    dvio::fuzz::MustLoad([&] {
      std::istringstream written_in(written);
      dvio::ApplySystemOptions(written_in, "written.yaml", &again);
    });
    dvio::fuzz::Require(dvio::SystemOptionsToYaml(again) == written, "system options round trip");
  }
  return 0;
}
