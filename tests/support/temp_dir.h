// Per-test temporary directory (unique per test and process, so `ctest -j` never races) and
// file writer; DVIO_EXPECT_THROW_WITH. Used by every test folder.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

namespace dvio::testing {

// A fresh directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("dvio_") + (info ? info->test_suite_name() : "t") + "_" +
                       (info ? info->name() : "x") + "_" + std::to_string(::getpid());
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string Path(const std::string& relative = "") const {
    return relative.empty() ? path_.string() : (path_ / relative).string();
  }
  // Writes `text` to Path(relative), creating parent folders; returns the path.
  std::string Write(const std::string& relative, const std::string& text) const {
    const std::filesystem::path p = path_ / relative;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream out(p, std::ios::binary);
    out << text;
    return p.string();
  }

 private:
  std::filesystem::path path_;
};

// Asserts that `statement` throws an exception whose what() contains every `parts`.
#define DVIO_EXPECT_THROW_WITH(statement, ...)                                      \
  do {                                                                              \
    bool dvio_thrown = false;                                                       \
    try {                                                                           \
      statement;                                                                    \
    } catch (const std::exception& e) {                                             \
      dvio_thrown = true;                                                           \
      for (const std::string& part : std::initializer_list<std::string>{__VA_ARGS__}) {                            \
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos)              \
            << "message '" << e.what() << "' lacks '" << part << "'";               \
      }                                                                             \
    }                                                                               \
    EXPECT_TRUE(dvio_thrown) << "expected an exception from " #statement;           \
  } while (0)

}  // namespace dvio::testing
