// Strict text parsing; see text_parsing.h for the rationale.
#include "dvio/io/text_parsing.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>

namespace dvio {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

}  // namespace

void EmitWarning(const WarningSink& sink, const std::string& message) {
  if (sink) {
    sink(message);
  } else {
    std::cerr << "warning: " << message << "\n";
  }
}

std::string_view Trim(std::string_view s) {
  size_t begin = 0, end = s.size();
  while (begin < end && IsSpace(s[begin])) ++begin;
  while (end > begin && IsSpace(s[end - 1])) --end;
  return s.substr(begin, end - begin);
}

std::vector<std::string_view> SplitFields(std::string_view line, Delimiter delimiter) {
  std::vector<std::string_view> fields;
  line = Trim(line);
  if (line.empty()) return fields;
  if (delimiter == Delimiter::kAuto) {
    delimiter = line.find(',') != std::string_view::npos ? Delimiter::kComma : Delimiter::kWhitespace;
  }
  if (delimiter == Delimiter::kComma) {
    size_t start = 0;
    while (true) {
      const size_t comma = line.find(',', start);
      fields.push_back(Trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                                : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    return fields;
  }
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
  return fields;
}

bool ParseDouble(std::string_view token, double* out) {
  token = Trim(token);
  if (token.empty()) return false;
  if (token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return false;
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  // from_chars reports out-of-range for subnormal results too; treat overflow as failure
  // but accept underflow to zero/subnormal (a value like 1e-320 is still a number).
  if (ptr != token.data() + token.size()) return false;
  if (ec == std::errc::result_out_of_range) {
    // from_chars leaves `value` untouched here; strtod tells overflow (HUGE_VAL) from
    // underflow (a tiny or zero result).
    value = std::strtod(std::string(token).c_str(), nullptr);
    if (std::isinf(value)) return false;
  } else if (ec != std::errc()) {
    return false;
  }
  *out = value;
  return true;
}

bool ParseScaledDecimal(std::string_view token, int scale, ParsedNumber* out) {
  token = Trim(token);
  ParsedNumber result;
  size_t i = 0;
  bool negative = false;
  if (i < token.size() && (token[i] == '+' || token[i] == '-')) {
    negative = token[i] == '-';
    ++i;
  }
  std::string digits;  // mantissa digits without the point
  int fraction_digits = 0;
  bool any_digit = false;
  while (i < token.size() && token[i] >= '0' && token[i] <= '9') {
    digits.push_back(token[i++]);
    any_digit = true;
  }
  if (i < token.size() && token[i] == '.') {
    result.had_fraction = true;
    ++i;
    while (i < token.size() && token[i] >= '0' && token[i] <= '9') {
      digits.push_back(token[i++]);
      ++fraction_digits;
      any_digit = true;
    }
  }
  if (!any_digit) return false;
  long exponent = 0;
  if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
    result.had_exponent = true;
    ++i;
    bool exp_negative = false;
    if (i < token.size() && (token[i] == '+' || token[i] == '-')) {
      exp_negative = token[i] == '-';
      ++i;
    }
    bool any_exp_digit = false;
    while (i < token.size() && token[i] >= '0' && token[i] <= '9') {
      if (exponent < 100000) exponent = exponent * 10 + (token[i] - '0');
      ++i;
      any_exp_digit = true;
    }
    if (!any_exp_digit) return false;
    if (exp_negative) exponent = -exponent;
  }
  if (i != token.size()) return false;
  // Strip leading zeros.
  const size_t first_nonzero = digits.find_first_not_of('0');
  if (first_nonzero == std::string::npos) {
    result.value = 0;
    *out = result;
    return true;
  }
  digits = digits.substr(first_nonzero);
  result.significant_digits = static_cast<int>(digits.size());
  // value = digits * 10^shift
  const long shift = exponent - fraction_digits + scale;
  if (shift > 19) return false;  // overflow for any non-zero mantissa
  std::string integer_part = digits;
  std::string dropped;
  if (shift >= 0) {
    integer_part.append(static_cast<size_t>(shift), '0');
  } else {
    const size_t drop = static_cast<size_t>(-shift);
    if (drop >= integer_part.size()) {
      dropped = std::string(drop - integer_part.size(), '0') + integer_part;
      integer_part.clear();
    } else {
      dropped = integer_part.substr(integer_part.size() - drop);
      integer_part.resize(integer_part.size() - drop);
    }
  }
  const uint64_t limit = negative ? static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) + 1
                                  : static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
  uint64_t magnitude = 0;
  for (char c : integer_part) {
    const uint64_t d = static_cast<uint64_t>(c - '0');
    if (magnitude > (limit - d) / 10) return false;
    magnitude = magnitude * 10 + d;
  }
  if (!dropped.empty()) {
    result.exact = dropped.find_first_not_of('0') == std::string::npos;
    if (dropped[0] >= '5') {
      if (magnitude == limit) return false;
      ++magnitude;
    }
  }
  result.value = negative ? static_cast<int64_t>(0 - magnitude) : static_cast<int64_t>(magnitude);
  if (negative && magnitude == limit) result.value = std::numeric_limits<int64_t>::min();
  *out = result;
  return true;
}

bool ParseTimestampNs(std::string_view token, const TimestampParseOptions& options, int64_t* t_ns,
                      std::string* why, std::string* warning) {
  ParsedNumber number;
  const std::string text(Trim(token));
  if (text.empty()) {
    *why = "empty timestamp field";
    return false;
  }
  if (!ParseScaledDecimal(text, 0, &number)) {
    *why = "timestamp '" + text + "' is not an integer number of nanoseconds";
    return false;
  }
  if (number.had_exponent || number.had_fraction) {
    const std::string what = "timestamp '" + text + "' is in floating-point notation (" +
                             std::to_string(number.significant_digits) +
                             " significant digits; a spreadsheet may have rounded it)";
    if (!options.allow_float_notation) {
      *why = what + "; EuRoC timestamps are integer nanoseconds (dvio run/imu --allow-float-notation, or "
                    "TimestampParseOptions::allow_float_notation, accepts it as written)";
      return false;
    }
    if (!number.exact) {
      *why = what + " and is not a whole number of nanoseconds";
      return false;
    }
    if (warning != nullptr) *warning = what + "; accepted as " + std::to_string(number.value);
  }
  if (number.value < 0) {
    *why = "timestamp '" + text + "' is negative";
    return false;
  }
  *t_ns = number.value;
  return true;
}

bool ParseTimestampSeconds(std::string_view token, int64_t* t_ns, std::string* why) {
  ParsedNumber number;
  const std::string text(Trim(token));
  if (!ParseScaledDecimal(text, 9, &number)) {
    *why = "timestamp '" + text + "' is not a number of seconds";
    return false;
  }
  if (number.value < 0) {
    *why = "timestamp '" + text + "' is negative";
    return false;
  }
  *t_ns = number.value;
  return true;
}

TableReader::TableReader(const std::string& path, Delimiter delimiter)
    : path_(path), delimiter_(delimiter), stream_(&file_) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ParseError(path, 0, "is a directory, expected a text file");
  }
  file_.open(path, std::ios::binary);
  if (!file_) {
    throw ParseError(path, 0, std::string("cannot open file: ") + std::strerror(errno));
  }
}

TableReader::TableReader(std::istream& in, const std::string& name, Delimiter delimiter)
    : path_(name), delimiter_(delimiter), stream_(&in) {}

bool TableReader::Next() {
  while (std::getline(*stream_, line_)) {
    ++line_number_;
    if (line_number_ == 1 && line_.size() >= 3 && line_.compare(0, 3, "\xEF\xBB\xBF") == 0) {
      line_.erase(0, 3);
    }
    while (!line_.empty() && (line_.back() == '\r' || line_.back() == '\n')) line_.pop_back();
    const std::string_view trimmed = Trim(line_);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    if (line_.find('\0') != std::string::npos) Fail("binary data (NUL byte) in a text file");
    fields_ = SplitFields(line_, delimiter_);
    return true;
  }
  if (stream_->bad()) throw ParseError(path_, line_number_, "read error");
  fields_.clear();
  return false;
}

void TableReader::Fail(const std::string& message) const {
  throw ParseError(path_, line_number_, message);
}

std::string TableReader::Where(const std::string& message) const {
  return path_ + ":" + std::to_string(line_number_) + ": " + message;
}

void HandleBadRow(const TableReader& reader, RowPolicy policy, const std::string& reason,
                  const WarningSink& sink, ReadReport* report) {
  if (policy == RowPolicy::kError) reader.Fail(reason);
  const std::string message = reader.Where("skipped row: " + reason);
  if (report != nullptr) {
    ++report->rows_skipped;
    report->warnings.push_back(message);
  }
  EmitWarning(sink, message);
}

std::string ReadTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ParseError(path, 0, "is a directory, expected a file");
  }
  std::ifstream stream(path, std::ios::binary);
  if (!stream) throw ParseError(path, 0, std::string("cannot open file: ") + std::strerror(errno));
  return ReadTextStream(stream);
}

std::string ReadTextStream(std::istream& in) {
  std::ostringstream buffer;
  if (in.peek() != std::char_traits<char>::eof()) buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace dvio
