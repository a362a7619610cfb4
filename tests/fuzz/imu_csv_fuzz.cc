// libFuzzer target: EuRoC IMU csv reader (io/imu_data.h), strict and lenient policies.
// Accepted output: finite samples, strictly increasing timestamps.
#include <sstream>

#include "dvio/io/imu_data.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::ImuReadOptions options;
    if (lenient) {
      options.malformed = options.non_finite = options.non_monotonic = dvio::RowPolicy::kSkip;
      options.timestamps.allow_float_notation = true;
      options.max_gap_ns = 1000;
    }
    options.warn = [](const std::string&) {};
    dvio::fuzz::Try([&] {
      std::istringstream in(text);
      const auto samples = dvio::ReadImuCsv(in, "fuzz.csv", options);
      for (size_t i = 0; i < samples.size(); ++i) {
        dvio::fuzz::Require(samples[i].gyro_rad_s.allFinite() && samples[i].accel_m_s2.allFinite(), "finite IMU");
        dvio::fuzz::Require(samples[i].t_ns >= 0 && (i == 0 || samples[i].t_ns > samples[i - 1].t_ns),
                            "increasing IMU timestamps");
      }
    });
  }
  return 0;
}
