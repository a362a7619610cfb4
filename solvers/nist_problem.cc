// NIST StRD reader and solve (nist_problem.h).
#include "dvio/solvers/nist_problem.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dvio/factors/nist_factors.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

[[noreturn]] void Fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + what);
}

double Number(std::string_view token, const std::string& path, int line, const char* what) {
  double v;
  if (!ParseDouble(token, &v)) Fail(path, line, std::string(what) + ": '" + std::string(token) + "' is not a number");
  if (!std::isfinite(v)) Fail(path, line, std::string(what) + " is not finite");
  return v;
}

}  // namespace

double LogRelativeError(double value, double certified) {
  const double err = certified == 0 ? std::abs(value) : std::abs(value - certified) / std::abs(certified);
  if (err == 0) return 15.0;
  return std::min(15.0, -std::log10(err));
}

NistProblem ReadNistProblem(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open NIST StRD file");
  return ReadNistProblem(in, path);
}

NistProblem ReadNistProblem(std::istream& in, const std::string& path) {
  NistProblem p;
  p.path = path;
  std::vector<std::string> lines;
  for (std::string s; std::getline(in, s);) lines.push_back(s);
  std::vector<std::vector<double>> params;  // start1, start2, certified
  bool have_rss = false;
  int data_line = -1;
  int num_predictors = 0;
  for (size_t k = 0; k < lines.size(); ++k) {
    const int ln = static_cast<int>(k) + 1;
    const std::string_view t = Trim(lines[k]);
    const auto f = SplitFields(t, Delimiter::kWhitespace);
    if (f.empty()) continue;
    if (t.rfind("Dataset Name:", 0) == 0) {
      if (f.size() < 3) Fail(path, ln, "expected 'Dataset Name: <name>'");
      p.name = std::string(f[2]);
    } else if (f.size() >= 2 && f[0].size() >= 2 && f[0][0] == 'b' && f[1] == "=") {
      if (f.size() < 5) Fail(path, ln, "expected 'bK = start1 start2 certified stddev'");
      params.push_back({Number(f[2], path, ln, "start 1"), Number(f[3], path, ln, "start 2"),
                        Number(f[4], path, ln, "certified value")});
    } else if (t.rfind("Residual Sum of Squares:", 0) == 0) {
      p.certified_rss = Number(f.back(), path, ln, "residual sum of squares");
      have_rss = true;
    } else if (f[0] == "Data:" && f.size() >= 3 && f[1] == "y") {
      data_line = static_cast<int>(k) + 1;
      num_predictors = static_cast<int>(f.size()) - 2;
      break;
    }
  }
  if (p.name.empty()) Fail(path, 0, "no 'Dataset Name:' line (not a NIST StRD file?)");
  const NistModelInfo* info;
  try {
    info = &NistModel(p.name);
  } catch (const std::invalid_argument& e) {
    Fail(path, 0, e.what());
  }
  if (static_cast<int>(params.size()) != info->num_parameters) {
    Fail(path, 0, std::to_string(params.size()) + " parameter lines (bK = ...), model " + p.name +
                      " has " + std::to_string(info->num_parameters));
  }
  if (!have_rss) Fail(path, 0, "no 'Residual Sum of Squares:' line");
  if (data_line < 0) Fail(path, 0, "no 'Data:   y  x' header");
  if (num_predictors != info->num_predictors) {
    Fail(path, data_line, "data header names " + std::to_string(num_predictors) +
                              " predictors, model " + p.name + " has " + std::to_string(info->num_predictors));
  }
  const int P = info->num_parameters;
  p.starts.resize(P, 2);
  p.certified.resize(P);
  for (int i = 0; i < P; ++i) {
    p.starts(i, 0) = params[i][0];
    p.starts(i, 1) = params[i][1];
    p.certified(i) = params[i][2];
  }
  std::vector<std::vector<double>> rows;
  for (size_t k = data_line; k < lines.size(); ++k) {
    const int ln = static_cast<int>(k) + 1;
    const auto f = SplitFields(Trim(lines[k]), Delimiter::kWhitespace);
    if (f.empty()) continue;
    if (static_cast<int>(f.size()) != 1 + num_predictors) {
      Fail(path, ln, std::to_string(f.size()) + " fields, expected " + std::to_string(1 + num_predictors) + " (y x...)");
    }
    std::vector<double> row;
    for (auto tok : f) row.push_back(Number(tok, path, ln, "data value"));
    rows.push_back(row);
  }
  if (rows.empty()) Fail(path, data_line, "no data rows");
  p.y.resize(rows.size());
  p.x.resize(rows.size(), num_predictors);
  for (size_t r = 0; r < rows.size(); ++r) {
    p.y(r) = rows[r][0];
    for (int c = 0; c < num_predictors; ++c) p.x(r, c) = rows[r][1 + c];
  }
  return p;
}

OptimizerOptions NistOptimizerOptions() {
  OptimizerOptions o;
  o.linear_solver = "dense";
  o.max_iterations = 5000;
  o.function_tolerance = 1e-15;
  o.parameter_tolerance = 1e-15;
  o.gradient_tolerance = 1e-20;
  o.max_lambda = 1e32;
  o.stationarity_tolerance = 1e-6;
  o.scaling = OptimizerOptions::Scaling::kMore;
  o.geodesic_acceleration = true;
  o.max_relative_step = 1.0;
  return o;
}

NistResult SolveNist(const NistProblem& p, int start, const OptimizerOptions& options) {
  if (start != 0 && start != 1) throw std::invalid_argument("NIST start must be 0 or 1");
  const Key key('p', 0);
  FactorGraph graph;
  for (int r = 0; r < p.y.size(); ++r) {
    graph.Add(MakeNistFactor(p.name, key, p.y(r), p.x(r, 0), p.x.cols() > 1 ? p.x(r, 1) : 0.0));
  }
  Values values;
  values.Insert(key, Variable(Eigen::VectorXd(p.starts.col(start))));  // VectorN, even for P = 3
  NistResult result;
  result.summary = Optimizer(graph, options).Optimize(&values);
  result.parameters = values.at<Eigen::VectorXd>(key);
  result.rss = 2.0 * graph.Error(values);
  result.rss_lre = LogRelativeError(result.rss, p.certified_rss);
  result.min_parameter_lre = 15.0;
  for (int i = 0; i < p.certified.size(); ++i) {
    result.min_parameter_lre = std::min(result.min_parameter_lre,
                                        LogRelativeError(result.parameters(i), p.certified(i)));
  }
  return result;
}

}  // namespace dvio
