// libFuzzer target: the camera image list cam*/data.csv (io/euroc_dataset.h ReadImageList),
// strict and lenient policies; file existence is not checked (no file system in the loop).
// Accepted output: strictly increasing non-negative timestamps, non-empty file names.
#include <sstream>

#include "dvio/io/euroc_dataset.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::EurocOptions options;
    if (lenient) {
      options.image_rows = options.non_monotonic = dvio::RowPolicy::kSkip;
      options.timestamps.allow_float_notation = true;
    }
    options.warn = [](const std::string&) {};
    dvio::fuzz::Try([&] {
      std::istringstream in(text);
      dvio::ReadReport report;
      const auto list = dvio::ReadImageList(in, "cam0/data.csv", "cam0/data", options, &report, false);
      dvio::fuzz::Require(static_cast<int>(list.size()) == report.rows_read, "rows_read counts the list");
      for (size_t i = 0; i < list.size(); ++i) {
        dvio::fuzz::Require(list[i].t_ns >= 0 && (i == 0 || list[i].t_ns > list[i - 1].t_ns),
                            "increasing image timestamps");
        dvio::fuzz::Require(list[i].path.size() > std::string("cam0/data/").size(), "a file name");
      }
    });
  }
  return 0;
}
