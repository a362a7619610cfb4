// libFuzzer target: trajectory format detection and the TUM/ASL readers
// (io/ground_truth.h), strict and lenient policies.
#include "dvio/io/ground_truth.h"
#include "tests/io/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::WriteInput(data, size, ".txt");
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::TrajectoryReadOptions options;
    if (lenient) {
      options.malformed = options.non_finite = options.non_monotonic = dvio::RowPolicy::kSkip;
      options.timestamps.allow_float_notation = true;
    }
    options.warn = [](const std::string&) {};
    try {
      dvio::ReadTrajectory(path, options);
    } catch (const std::exception&) {
    }
  }
  return 0;
}
