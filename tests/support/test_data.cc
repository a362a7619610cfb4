#include "tests/support/test_data.h"

#include <cstdlib>
#include <filesystem>

namespace dvio::testing {

std::string DataDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("DVIO_DATA_DIR"); env != nullptr && *env != '\0') {
    return fs::is_directory(env) ? std::string(env) : std::string();
  }
  const std::string fallback = DVIO_DEFAULT_DATA_DIR;
  return fs::is_directory(fallback) ? fallback : std::string();
}

std::string DataPath(const std::string& relative) {
  const std::string root = DataDir();
  if (root.empty()) return {};
  const std::string path = root + "/" + relative;
  return std::filesystem::exists(path) ? path : std::string();
}

}  // namespace dvio::testing
