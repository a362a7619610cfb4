// libFuzzer target: the number and timestamp parsers (io/text_parsing.h) on raw tokens,
// with a round-trip property: an accepted integer timestamp prints back to itself.
#include <cstdlib>
#include <string>

#include "dvio/io/text_parsing.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string token(reinterpret_cast<const char*>(data), size);
  double d = 0;
  dvio::ParseDouble(token, &d);
  dvio::ParsedNumber n;
  for (int scale : {0, 9, -3}) dvio::ParseScaledDecimal(token, scale, &n);
  int64_t t = 0;
  std::string why, warning;
  dvio::TimestampParseOptions strict;
  if (dvio::ParseTimestampNs(token, strict, &t, &why, &warning)) {
    dvio::ParsedNumber back;
    if (!dvio::ParseScaledDecimal(std::to_string(t), 0, &back) || back.value != t) std::abort();
  }
  dvio::ParseTimestampSeconds(token, &t, &why);
  dvio::SplitFields(token);
  return 0;
}
