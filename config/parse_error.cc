#include "dvio/config/parse_error.h"

namespace dvio {
namespace {

std::string Located(const std::string& file, int line, const std::string& key, const std::string& message) {
  std::string s = line > 0 ? file + ":" + std::to_string(line) : file;
  if (!key.empty()) s += ": key '" + key + "'";
  return s + ": " + message;
}

}  // namespace

ParseError::ParseError(const std::string& file, int line, const std::string& message)
    : ParseError(file, line, "", message) {}

ParseError::ParseError(const std::string& file, int line, const std::string& key, const std::string& message)
    : std::runtime_error(Located(file, line, key, message)), file_(file), line_(line), key_(key), message_(message) {}

}  // namespace dvio
