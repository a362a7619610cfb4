// Strict text parsing for every dvio reader (CSV, TUM, Kalibr/DSO text files).
//
// Why not std::stod/istream: they accept trailing junk ("1.5abc"), silently round
// 19-digit nanosecond timestamps through double, and give no file/line. Every function
// here parses the whole token or fails; errors are dvio::ParseError naming "file:line".
//
// Timestamps are parsed as exact decimals (no double round trip): "1403715274.30214"
// seconds -> 1403715274302140000 ns exactly; "1.403715278958106041e+09" -> ...041 ns.
// A spreadsheet-mangled integer such as "1.40363657975856E+018" is recognised
// (ParsedNumber::had_exponent / had_fraction) so readers can refuse it by default: it
// carries only 15 significant digits, i.e. up to microseconds of the timestamp are lost.
#pragma once

#include <cstdint>
#include <fstream>
#include <istream>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "dvio/config/parse_error.h"

namespace dvio {

// What a reader does with a row it cannot use (malformed, non-finite, out of order).
enum class RowPolicy {
  kError,  // throw ParseError naming file:line (the default everywhere)
  kSkip,   // drop the row, count it in ReadReport and log a warning naming file:line
};

// Warning sink: readers call it once per skipped row. Empty: print "warning: <msg>" to
// stderr.
using WarningSink = std::function<void(const std::string&)>;
void EmitWarning(const WarningSink& sink, const std::string& message);

// What a reader did (optional output of every reader).
struct ReadReport {
  int rows_read = 0;                  // data rows accepted
  int rows_skipped = 0;               // data rows dropped under RowPolicy::kSkip
  std::vector<std::string> warnings;  // one "file:line: reason" per skipped row
};

// Trims ASCII whitespace (space, tab, CR, LF) at both ends.
std::string_view Trim(std::string_view s);

// Splits a row into trimmed fields. kAuto: commas if the row has any, else runs of
// whitespace (TUM). Empty fields between commas are kept (as "").
enum class Delimiter { kAuto, kComma, kWhitespace };
std::vector<std::string_view> SplitFields(std::string_view line, Delimiter delimiter = Delimiter::kAuto);

// Strict double: the whole trimmed token must be a number ("nan"/"inf" are accepted and
// returned as such; callers check finiteness to report them by name). False on failure.
bool ParseDouble(std::string_view token, double* out);

// Result of ParseScaledDecimal.
struct ParsedNumber {
  int64_t value = 0;          // round(token * 10^scale), half away from zero
  bool exact = true;          // no non-zero digits were rounded off
  bool had_exponent = false;  // token used e/E notation
  bool had_fraction = false;  // token had a decimal point
  int significant_digits = 0; // digits in the mantissa after leading zeros
};

// Exact decimal parse of token * 10^scale into int64 (scale 0: integer nanoseconds,
// scale 9: seconds to nanoseconds). Accepts [+-]digits[.digits][(e|E)[+-]digits].
// False on syntax error or int64 overflow.
bool ParseScaledDecimal(std::string_view token, int scale, ParsedNumber* out);

// Timestamp field policy shared by the readers.
struct TimestampParseOptions {
  // Accept integer timestamps written in floating-point notation (e.g. a spreadsheet's
  // "1.40363657975856E+018"): they are converted exactly as written and a warning is
  // logged. Default false: such a field is a ParseError, because the original value
  // cannot be recovered from 15 significant digits.
  bool allow_float_notation = false;
};

// Parses an integer-nanosecond timestamp field under `options`; on failure returns false
// and sets *why to a human-readable reason (warning text in *warning when accepted with
// loss). Negative timestamps are rejected.
bool ParseTimestampNs(std::string_view token, const TimestampParseOptions& options, int64_t* t_ns,
                      std::string* why, std::string* warning);

// Parses a seconds timestamp (TUM) exactly to nanoseconds (digits beyond 1 ns rounded).
bool ParseTimestampSeconds(std::string_view token, int64_t* t_ns, std::string* why);

// Line-by-line reader of a text table. Skips blank lines and lines whose first
// non-blank character is '#' (EuRoC and TUM headers). Handles CRLF and a UTF-8 BOM.
class TableReader {
 public:
  // Throws ParseError(path, 0, ...) if the file cannot be opened or is a directory.
  explicit TableReader(const std::string& path, Delimiter delimiter = Delimiter::kAuto);
  // Reads `in` (not owned; must outlive the reader); `name` stands for the file in
  // messages ("<name>:<line>: ...").
  TableReader(std::istream& in, const std::string& name, Delimiter delimiter = Delimiter::kAuto);
  TableReader(const TableReader&) = delete;
  TableReader& operator=(const TableReader&) = delete;

  // Advances to the next data row; false at end of file.
  bool Next();
  int line_number() const { return line_number_; }
  const std::string& line() const { return line_; }
  const std::vector<std::string_view>& fields() const { return fields_; }
  const std::string& path() const { return path_; }

  // ParseError at the current line.
  [[noreturn]] void Fail(const std::string& message) const;
  // "path:line: message" for warnings.
  std::string Where(const std::string& message) const;

 private:
  std::string path_;
  Delimiter delimiter_;
  std::ifstream file_;    // the opened file (path constructor)
  std::istream* stream_;  // what is read: &file_ or the caller's stream
  std::string line_;
  std::vector<std::string_view> fields_;
  int line_number_ = 0;
};

// Handles a bad row under `policy`: throws ParseError for kError; for kSkip records the
// warning in `report` (if any), emits it through `sink`, and returns.
void HandleBadRow(const TableReader& reader, RowPolicy policy, const std::string& reason,
                  const WarningSink& sink, ReadReport* report);

// Reads a whole small text file (YAML, camera.txt); ParseError(path, 0) if unreadable.
std::string ReadTextFile(const std::string& path);
// Reads what is left of `in` (the in-memory readers' std::istream overloads).
std::string ReadTextStream(std::istream& in);

}  // namespace dvio
