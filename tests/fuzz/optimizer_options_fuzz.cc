// libFuzzer target: the optimizer options YAML (solvers/optimizer.h LoadOptimizerOptions).
// That loader only takes a path (solvers/optimizer.* is another work area's; no stream
// overload was added), so each input goes through a file in /dev/shm (tmpfs) when there
// is one, else /tmp.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "dvio/solvers/optimizer.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path =
      std::string(std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp") + "/dvio_fuzz_optimizer_" +
      std::to_string(getpid()) + ".yaml";
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  dvio::fuzz::Try([&] { dvio::LoadOptimizerOptions(path); });
  return 0;
}
