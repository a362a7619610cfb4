// NIST StRD nonlinear regression problems (the .dat files of
// https://www.itl.nist.gov/div898/strd/nls/, as shipped with Ceres): reader, the factor
// graph of factors/nist_factors.h, and a solve from either start vector with dvio's LM.
#pragma once

#include <Eigen/Core>
#include <istream>
#include <string>
#include <vector>

#include "dvio/solvers/optimizer.h"

namespace dvio {

struct NistProblem {
  std::string name;                       // "Dataset Name:" (e.g. Misra1a)
  std::string path;
  Eigen::MatrixXd starts;                 // P x 2 (Start 1, Start 2)
  Eigen::VectorXd certified;              // P
  double certified_rss = 0;
  Eigen::VectorXd y;                      // N responses
  Eigen::MatrixXd x;                      // N x (1 or 2) predictors
};

// Throws std::runtime_error "<file>:<line>: ..." on malformed input (missing sections,
// non-numbers, NaN, a parameter count that does not match the named model).
NistProblem ReadNistProblem(const std::string& path);
// The same from a stream (e.g. in-memory text); `name` stands for the file in messages.
NistProblem ReadNistProblem(std::istream& in, const std::string& name);

struct NistResult {
  Eigen::VectorXd parameters;
  double rss = 0;                          // sum of squared residuals at `parameters`
  OptimizerSummary summary;
  // Log relative errors (digits of agreement, capped at 15) vs the certified values.
  double min_parameter_lre = 0;
  double rss_lre = 0;
};

// Options used for NIST: LM on the dense solver, max 5000 iterations (MGH10 from start 1
// takes ~1200; each costs microseconds) and tight tolerances (the certified values have 11
// digits; stopping early would lose them), and the core's robust settings
// (solvers/trust_region.h): Moré scaling, geodesic acceleration, relative step bound 1 (a
// parameter may at most double or vanish per step), the stationarity check at 1e-6.
// Measured on all 27 problems from both starts (docs/DESIGN.md, "one optimizer core").
OptimizerOptions NistOptimizerOptions();

NistResult SolveNist(const NistProblem& problem, int start /* 0 or 1 */,
                     const OptimizerOptions& options = NistOptimizerOptions());

// -log10(|value - certified| / |certified|), capped at 15 (NIST's LRE).
double LogRelativeError(double value, double certified);

}  // namespace dvio
