// Running a program from a test (the dvio program through ctest, DVIO_BIN_DIR; scripts;
// python) and reading what it wrote: the one popen runner of the test suite.
#pragma once

#include <sys/wait.h>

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

// Runs `command` through the shell; *output = its stdout and stderr. The exit code, or -1
// if it did not exit normally (killed by a signal, or the shell could not be started).
inline int RunShell(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) output->append(buffer, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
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
