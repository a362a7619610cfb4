// libFuzzer target: the 8-bit greyscale PNG fast path (io/png_decoder.h) on raw bytes. It
// must never crash, and what it accepts must be what cv::imdecode (libpng) decodes,
// pixel for pixel.
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "dvio/io/png_decoder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dvio::PngGreyDecoder decoder;
  cv::Mat out;
  if (!decoder.Decode(data, size, &out)) return 0;
  cv::Mat oracle;
  try {
    oracle = cv::imdecode(std::vector<uint8_t>(data, data + size), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    std::abort();
  }
  if (oracle.empty() || oracle.type() != out.type() || oracle.size() != out.size() ||
      cv::norm(oracle, out, cv::NORM_INF) != 0.0) {
    std::abort();
  }
  return 0;
}
