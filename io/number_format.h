// Number formatting for dvio's writers: shortest text that round-trips exactly.
#pragma once

#include <cstdint>
#include <string>

namespace dvio {

// Shortest decimal that parses back to the same double (std::to_chars).
std::string FormatDouble(double value);

// Nanoseconds as exact decimal seconds ("1403715274.302140000"), nine fraction digits.
std::string FormatSeconds(int64_t t_ns);

// The same texts written into [first, last) (no allocation, no terminating NUL); return the
// end of the text. Throw std::length_error if the range is too short.
char* FormatDoubleTo(char* first, char* last, double value);
char* FormatSecondsTo(char* first, char* last, int64_t t_ns);

}  // namespace dvio
