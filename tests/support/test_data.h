// Where tests find ../shared/data, and how they skip when it is absent (a user's clone).
#pragma once

#include <string>

namespace dvio::testing {

// The data root: $DVIO_DATA_DIR if set, else <source>/../shared/data. Empty if neither
// exists.
std::string DataDir();

// DataDir() + "/" + relative, or empty if DataDir() is empty or the path does not exist.
std::string DataPath(const std::string& relative);

}  // namespace dvio::testing

// Skips the current test with a clear message when `relative` is not under the data root.
#define DVIO_REQUIRE_DATA(var, relative)                                               \
  const std::string var = ::dvio::testing::DataPath(relative);                         \
  if (var.empty()) {                                                                   \
    GTEST_SKIP() << "shared data '" << (relative)                                      \
                 << "' not found: set DVIO_DATA_DIR to the shared/data folder (CI has " \
                    "it; a user's clone does not)";                                    \
  }
