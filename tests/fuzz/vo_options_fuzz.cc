// libFuzzer target: the frontend options YAML (frontend/vo_options_yaml.h). An accepted
// file's options, written and loaded again, are the same options.
#include "dvio/frontend/vo_options_yaml.h"
#include "tests/fuzz/options_fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto root = dvio::fuzz::ParseYaml(dvio::fuzz::Text(data, size));
  if (!root) return 0;
  dvio::fuzz::Try([&] {
    dvio::VisualOdometryOptions o;
    dvio::ApplyVisualOdometryOptions(*root, "vo.yaml", &o);
    const std::string written = dvio::VisualOdometryOptionsToYaml(o);
    dvio::VisualOdometryOptions again;
    dvio::ApplyVisualOdometryOptions(YAML::Load(written), "written.yaml", &again);
    dvio::fuzz::Require(dvio::VisualOdometryOptionsToYaml(again) == written,
                        "VO options round trip");
  });
  return 0;
}
