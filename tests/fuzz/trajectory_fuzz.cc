// libFuzzer target: trajectory format detection and the TUM/ASL readers
// (io/ground_truth.h), strict and lenient policies. Accepted output: finite unit-quaternion
// poses, strictly increasing timestamps.
#include <sstream>

#include "dvio/io/ground_truth.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::TrajectoryReadOptions options;
    if (lenient) {
      options.malformed = options.non_finite = options.non_monotonic = dvio::RowPolicy::kSkip;
      options.timestamps.allow_float_notation = true;
    }
    options.warn = [](const std::string&) {};
    dvio::fuzz::Try([&] {
      std::istringstream in(text);
      const dvio::Trajectory t = dvio::ReadTrajectory(in, "fuzz.txt", options);
      for (size_t i = 0; i < t.states.size(); ++i) {
        const dvio::TrajectoryState& s = t.states[i];
        dvio::fuzz::Require(dvio::fuzz::FinitePose(s.T_w_b), "finite unit pose");
        dvio::fuzz::Require(i == 0 || s.t_ns > t.states[i - 1].t_ns, "increasing trajectory timestamps");
        if (s.v_w_b) dvio::fuzz::Require(s.v_w_b->allFinite(), "finite velocity");
      }
    });
    // Reading as each format, whatever the first row says.
    for (auto format : {dvio::TrajectoryFormat::kTum, dvio::TrajectoryFormat::kAslPose,
                        dvio::TrajectoryFormat::kAslGroundTruth}) {
      dvio::fuzz::Try([&] {
        std::istringstream in(text);
        dvio::ReadTrajectoryAs(in, "fuzz.csv", format, options);
      });
    }
  }
  return 0;
}
