// libFuzzer target: the URDF rig reader (io/rig_calibration.h LoadUrdfTransforms; the XML
// parsing itself is urdfdom's). Accepted output: finite unit-rotation transforms.
#include <sstream>

#include "dvio/io/rig_calibration.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    for (const auto& [link, T] : dvio::LoadUrdfTransforms(in, "rig.urdf", "body")) {
      dvio::fuzz::Require(dvio::fuzz::FinitePose(T), "finite transform");
    }
  });
  return 0;
}
