// libFuzzer target: the optimizer options YAML (solvers/optimizer.h LoadOptimizerOptions,
// its std::istream overload: parsed from memory). An accepted file's options, written
// (OptimizerOptionsYaml, SaveOptimizerOptions's text) and loaded again, load without error
// and are the same options.
#include <sstream>

#include "dvio/solvers/optimizer.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(dvio::fuzz::Text(data, size));
  dvio::OptimizerOptions o;
  try {
    o = dvio::LoadOptimizerOptions(in, "optimizer.yaml", dvio::OptimizerOptions());
  } catch (const std::exception&) {
    return 0;  // a documented rejection
  }
  const std::string written = dvio::OptimizerOptionsYaml(o);
  std::istringstream again(written);
  dvio::OptimizerOptions r;
  try {
    r = dvio::LoadOptimizerOptions(again, "written.yaml", dvio::OptimizerOptions());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    dvio::fuzz::Require(false, "the written options load again");
  }
  dvio::fuzz::Require(dvio::OptimizerOptionsYaml(r) == written, "optimizer options round trip");
  return 0;
}
