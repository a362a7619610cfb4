// libFuzzer target: the backend and backend-replay options YAML (backend/options_yaml.h),
// including the `imu:` ImuParams section. An accepted file's options, written and loaded
// again, are the same options.
#include "dvio/backend/options_yaml.h"
#include "tests/fuzz/options_fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto root = dvio::fuzz::ParseYaml(dvio::fuzz::Text(data, size));
  if (!root) return 0;
  dvio::fuzz::Try([&] {
    dvio::BackendOptions o;
    dvio::ApplyBackendOptions(*root, "backend.yaml", &o);
    const std::string written = dvio::BackendOptionsToYaml(o);
    dvio::BackendOptions again;
    dvio::ApplyBackendOptions(YAML::Load(written), "written.yaml", &again);
    dvio::fuzz::Require(dvio::BackendOptionsToYaml(again) == written, "backend options round trip");
  });
  dvio::fuzz::Try([&] {
    dvio::ReplayOptions o;
    dvio::ApplyReplayOptions(*root, "replay.yaml", &o);
    const std::string written = dvio::ReplayOptionsToYaml(o);
    dvio::ReplayOptions again;
    dvio::ApplyReplayOptions(YAML::Load(written), "written.yaml", &again);
    dvio::fuzz::Require(dvio::ReplayOptionsToYaml(again) == written, "replay options round trip");
  });
  return 0;
}
