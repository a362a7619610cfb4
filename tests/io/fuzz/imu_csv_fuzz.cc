// libFuzzer target: EuRoC IMU csv reader (io/imu_data.h), strict and lenient policies.
#include "dvio/io/imu_data.h"
#include "tests/io/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::WriteInput(data, size, ".csv");
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::ImuReadOptions options;
    if (lenient) {
      options.malformed = options.non_finite = options.non_monotonic = dvio::RowPolicy::kSkip;
      options.timestamps.allow_float_notation = true;
      options.max_gap_ns = 1000;
    }
    options.warn = [](const std::string&) {};
    try {
      dvio::ReadImuCsv(path, options);
    } catch (const std::exception&) {
    }
  }
  return 0;
}
