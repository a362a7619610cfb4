// The 27 NIST StRD nonlinear least-squares models (NIST Statistical Reference Datasets,
// https://www.itl.nist.gov/div898/strd/nls/nls_main.shtml) as dvio factors: one scalar
// residual per observation, r = y - f(x; b), on ONE VectorN<P> variable holding b1..bP.
// Nelson is fitted as NIST states it, on log(y): r = log(y) - (b1 - b2 x1 exp(-b3 x2)).
//
// Jacobians are exact: each model is written once as a template on the scalar type and
// differentiated in forward mode with ceres::Jet (dual numbers; Ceres' jet.h is header-only),
// then checked against central differences in tests/solvers/nist_test.cc.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dvio/graph/factor.h"

namespace dvio {

struct NistModelInfo {
  std::string name;        // dataset name, e.g. "Misra1a"
  int num_parameters;      // P
  int num_predictors;      // 1, or 2 for Nelson
  std::string formula;     // as NIST writes it
};

// All 27 models, in NIST's order of difficulty (lower, average, higher).
const std::vector<NistModelInfo>& NistModels();
// Throws std::invalid_argument for an unknown name.
const NistModelInfo& NistModel(const std::string& name);

// The model value f(x; b) (b of size P) and the factor for one observation (y, x1[, x2]);
// y is the response as the data file gives it (MakeNistFactor takes log(y) for Nelson).
double NistModelValue(const std::string& name, const double* b, double x1, double x2 = 0.0);
std::shared_ptr<const Factor> MakeNistFactor(const std::string& name, Key parameters, double y,
                                             double x1, double x2 = 0.0);

}  // namespace dvio
