// Round-trip number formatting; see number_format.h.
#include "dvio/io/number_format.h"

#include <charconv>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace dvio {

std::string FormatDouble(double value) {
  char buffer[64];
  return std::string(buffer, FormatDoubleTo(buffer, buffer + sizeof(buffer), value));
}

std::string FormatSeconds(int64_t t_ns) {
  char buffer[48];
  return std::string(buffer, FormatSecondsTo(buffer, buffer + sizeof(buffer), t_ns));
}

char* FormatDoubleTo(char* first, char* last, double value) {
  const auto result = std::to_chars(first, last, value);
  if (result.ec != std::errc()) throw std::length_error("FormatDoubleTo: buffer too short");
  return result.ptr;
}

char* FormatSecondsTo(char* first, char* last, int64_t t_ns) {
  const bool negative = t_ns < 0;
  const uint64_t magnitude = negative ? 0 - static_cast<uint64_t>(t_ns) : static_cast<uint64_t>(t_ns);
  char buffer[48];
  const int n = std::snprintf(buffer, sizeof(buffer), "%s%llu.%09llu", negative ? "-" : "",
                              static_cast<unsigned long long>(magnitude / 1000000000ULL),
                              static_cast<unsigned long long>(magnitude % 1000000000ULL));
  if (n < 0 || n > last - first) throw std::length_error("FormatSecondsTo: buffer too short");
  std::memcpy(first, buffer, static_cast<size_t>(n));
  return first + n;
}

}  // namespace dvio
