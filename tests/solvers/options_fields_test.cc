// The solvers' option field lists (config/options.h): every member listed, every field
// through a save/load round trip (tests/support/options_checks.h).
#include <gtest/gtest.h>

#include "dvio/solvers/marginalizer.h"
#include "dvio/solvers/nist_problem.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/trust_region.h"
#include "tests/support/options_checks.h"

namespace dvio {
namespace {

TEST(OptionsFields, TrustRegionAndOptimizer) {
  testing::ExpectEveryMemberListed<TrustRegionOptions>("TrustRegionOptions");
  testing::ExpectEveryMemberListed<OptimizerOptions>("OptimizerOptions");
  testing::ExpectEveryMemberListed<MarginalizerOptions>("MarginalizerOptions");
  testing::ExpectEveryFieldRoundTrips<MarginalizerOptions>();
  testing::ExpectEveryFieldRoundTrips<TrustRegionOptions>();
  testing::ExpectEveryFieldRoundTrips<OptimizerOptions>(
      OptimizerOptions(), [](const std::string& text) {
        std::istringstream in(text);
        return LoadOptimizerOptions(in, "round_trip.yaml", OptimizerOptions());
      },
      [](const OptimizerOptions& o) { return OptimizerOptionsYaml(o); });
  // From the NIST defaults too (other enum values and tolerances).
  testing::ExpectEveryFieldRoundTrips<OptimizerOptions>(NistOptimizerOptions());
  // The frontend loops' policy, with the tracker's start and floor of lambda (the policy's
  // defaults 0 are not a valid multiplicative_clamped configuration).
  MultiplicativeLmPolicy policy;
  policy.initial_lambda = 0.01;
  policy.min_lambda = 1e-6;
  testing::ExpectEveryFieldRoundTrips<TrustRegionOptions>(MultiplicativeLmOptions(policy));
}

}  // namespace
}  // namespace dvio
