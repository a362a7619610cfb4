// The one error type of every dvio reader: CSV/TUM/Kalibr text files (io/text_parsing.h),
// calibration and options YAML (config/options_yaml.h). It names the file, the line and,
// for an option, its key.
#pragma once

#include <stdexcept>
#include <string>

namespace dvio {

// An input error located in a file: what() is "<file>:<line>: <message>", or, with a key,
// "<file>:<line>: key '<key>': <message>" (line 0: the file as a whole, printed as
// "<file>: ...").
class ParseError : public std::runtime_error {
 public:
  ParseError(const std::string& file, int line, const std::string& message);
  ParseError(const std::string& file, int line, const std::string& key, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }  // empty when the error is not an option's
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string message_;
};

}  // namespace dvio
