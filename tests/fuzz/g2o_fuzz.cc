// libFuzzer target: the g2o pose-graph reader (io/g2o.h), with and without accepting
// indefinite information. Accepted output: finite poses, finite symmetric information.
#include <sstream>

#include "dvio/io/g2o.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = dvio::fuzz::Text(data, size);
  for (int lenient = 0; lenient < 2; ++lenient) {
    dvio::G2oReadOptions options;
    options.allow_indefinite_information = lenient == 1;
    dvio::fuzz::Try([&] {
      std::istringstream in(text);
      const dvio::G2oGraph g = dvio::ReadG2o(in, "fuzz.g2o", options);
      dvio::fuzz::Require(g.dim == 2 || g.dim == 3, "dimension 2 or 3");
      for (const auto& [id, T] : g.poses3) dvio::fuzz::Require(dvio::fuzz::FinitePose(T), "finite vertex");
      for (const auto& e : g.edges3) {
        dvio::fuzz::Require(dvio::fuzz::FinitePose(e.measured), "finite edge");
        dvio::fuzz::Require(e.information.allFinite() && e.information.isApprox(e.information.transpose()),
                            "finite symmetric information");
      }
      for (const auto& e : g.edges2) dvio::fuzz::Require(e.information.allFinite(), "finite information");
      g.VertexIds();
    });
  }
  return 0;
}
