// libFuzzer target: the backend and backend-replay options YAML (backend/options_yaml.h),
// including the `imu:` ImuParams section. An accepted file's options, written and loaded
// again, load without error and are the same options.
#include "dvio/backend/options_yaml.h"
#include "tests/fuzz/options_fuzz_common.h"

namespace {

// Applies `root` to fresh options with `apply`; if accepted, writes them with `write`,
// loads that text again (which must not fail) and requires the same text back.
template <typename Options, typename Apply, typename Write>
void CheckRoundTrip(const YAML::Node& root, Apply apply, Write write, const char* what) {
  Options o;
  bool accepted = false;
  dvio::fuzz::Try([&] {
    apply(root, "options.yaml", &o);
    accepted = true;
  });
  if (!accepted) return;
  const std::string written = write(o);
  Options again;
  dvio::fuzz::MustLoad([&] { apply(YAML::Load(written), "written.yaml", &again); });
  dvio::fuzz::Require(write(again) == written, what);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto root = dvio::fuzz::ParseYaml(dvio::fuzz::Text(data, size));
  if (!root) return 0;
  CheckRoundTrip<dvio::BackendOptions>(*root, dvio::ApplyBackendOptions, dvio::BackendOptionsToYaml,
                                       "backend options round trip");
  CheckRoundTrip<dvio::ReplayOptions>(*root, dvio::ApplyReplayOptions, dvio::ReplayOptionsToYaml,
                                      "replay options round trip");
  return 0;
}
