// Shared checks for factor tests: the library's Jacobian checker at several random points.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <source_location>

#include "dvio/graph/jacobian_checker.h"

namespace dvio::testing {

// Checks `factor`'s Jacobians at `num_points` points: `base` perturbed with tangent noise of
// `sigma` (large sigma = large residuals). Returns the worst relative error seen. A failure
// is reported at the CALLER's file and line (`where` defaults to the call site), with the
// checker's report naming the wrong block.
inline double ExpectJacobiansOk(const Factor& factor, const Values& base, int num_points = 5,
                                double sigma = 0.5, const JacobianCheckOptions& options = {},
                                const std::source_location where = std::source_location::current()) {
  double worst = 0.0;
  for (int i = 0; i < num_points; ++i) {
    const Values x = RandomlyPerturbed(base, sigma, 1000 + i);
    const JacobianCheckReport report = CheckJacobians(factor, x, options);
    if (!report.ok) {
      ADD_FAILURE_AT(where.file_name(), static_cast<int>(where.line()))
          << factor.Name() << ": Jacobian check failed at point " << i << ":\n" << report.ToString();
    }
    for (const auto& b : report.blocks) worst = std::max(worst, b.max_rel_error);
  }
  return worst;
}

}  // namespace dvio::testing
