// libFuzzer target: the NIST StRD .dat reader (solvers/nist_problem.h). Accepted output:
// sizes consistent with the model, finite values.
#include <sstream>

#include "dvio/solvers/nist_problem.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  dvio::fuzz::Try([&] {
    std::istringstream in(text);
    const dvio::NistProblem p = dvio::ReadNistProblem(in, "fuzz.dat");
    dvio::fuzz::Require(p.starts.rows() == p.certified.size() && p.starts.cols() == 2, "parameter sizes");
    dvio::fuzz::Require(p.y.size() == p.x.rows() && p.y.size() > 0, "data sizes");
    dvio::fuzz::Require(p.starts.allFinite() && p.certified.allFinite() && p.y.allFinite() && p.x.allFinite(),
                        "finite values");
  });
  return 0;
}
