// Shared helper for the libFuzzer targets: the parsers read files, so each input is
// written to a per-process temporary file first. Expected rejections (ParseError and
// other std::exception) are fine; only sanitizer reports and crashes are findings.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace dvio::fuzz {

inline std::string WriteInput(const uint8_t* data, size_t size, const char* suffix) {
  const std::string path = "/tmp/dvio_fuzz_" + std::to_string(getpid()) + suffix;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f != nullptr) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  return path;
}

}  // namespace dvio::fuzz
