// Running the dvio program from a test (through ctest, DVIO_BIN_DIR) and reading what it
// wrote: shared by the run/corrupt tests (tests/frontend/run_command_test.cc) and the
// fault table (tests/app/fault_table_test.cc).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace dvio::testing {

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `command` through the shell with stderr merged into *output; the wait status.
inline int RunProgram(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe)) *output += buffer;
  return pclose(pipe);
}

// The dvio program (DVIO_BIN_DIR/dvio, set by ctest), or "" when it is not there.
inline std::string DvioProgram() {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string dvio = std::string(bin ? bin : "") + "/dvio";
  return bin && std::filesystem::exists(dvio) ? dvio : std::string();
}

// Data rows (not comments, not blank) of a trajectory file.
inline int CountPoses(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

}  // namespace dvio::testing
