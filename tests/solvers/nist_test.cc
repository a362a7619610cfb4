// NIST StRD: every model's Jacobian against central differences, and all 27 problems (18 in
// ../shared/data/nist, the 9 hard ones in tests/data/nist, see its README) solved to the
// certified digits from both start vectors, each with a "converged" verdict.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "dvio/factors/nist_factors.h"
#include "dvio/solvers/nist_problem.h"
#include "tests/support/factor_checks.h"
#include "tests/support/test_data.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

TEST(NistFactors, TwentySevenModels) { EXPECT_EQ(NistModels().size(), 27u); }

// Each model at 5 points around a generic parameter vector (large residuals: y far off).
TEST(NistFactors, JacobiansOfEveryModel) {
  for (const NistModelInfo& m : NistModels()) {
    SCOPED_TRACE(m.name);
    Eigen::VectorXd b(m.num_parameters);
    for (int i = 0; i < m.num_parameters; ++i) b(i) = 0.7 + 0.3 * i;
    if (m.name == "ENSO") b << 10, 3, 0.5, 44, -1.6, 0.5, 27, -0.05, 1.3;
    if (m.name == "Roszman1") b << 0.2, -6e-6, 1200, -180;
    if (m.name == "MGH10") b << 0.02, 4000, 250;
    if (m.name == "Bennett5") b << -2000, 50, 1;
    Values values;
    values.Insert(Key('p', 0), Variable(b));
    for (double x : {0.5, 2.0, 7.5}) {
      const auto f = MakeNistFactor(m.name, Key('p', 0), 100.0, x, 3.0);
      JacobianCheckOptions o;
      o.rel_tol = 1e-5;
      o.abs_tol = 1e-7;
      testing::ExpectJacobiansOk(*f, values, 5, 0.05, o);
    }
  }
}

std::vector<std::string> DatFiles(const std::string& dir) {
  std::vector<std::string> files;
  if (dir.empty() || !std::filesystem::is_directory(dir)) return files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".dat") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// The 9 problems the shared data lacks, committed with the tests (tests/data/nist/README.md).
std::vector<std::string> RepoNistFiles() {
  return DatFiles(std::string(DVIO_SOURCE_DIR) + "/tests/data/nist");
}

double RssAt(const NistProblem& p, const Eigen::VectorXd& b) {
  double rss = 0;
  for (int r = 0; r < p.y.size(); ++r) {
    const double x2 = p.x.cols() > 1 ? p.x(r, 1) : 0.0;
    const double y = p.name == "Nelson" ? std::log(p.y(r)) : p.y(r);
    const double e = y - NistModelValue(p.name, b.data(), p.x(r, 0), x2);
    rss += e * e;
  }
  return rss;
}

// The one exception: ../shared/data/nist/Roszman1.dat (Ceres' copy) prints the certified
// b1 as "1.20196866396E-0"; NIST's page gives 2.0196866396E-01. The file contradicts itself:
// its own certified RSS is reached only with 0.20196866396 (checked here), so the test
// compares against NIST's value.
TEST(Nist, Roszman1FileHasATypoInTheCertifiedB1) {
  DVIO_REQUIRE_DATA(path, "nist/Roszman1.dat");
  NistProblem p = ReadNistProblem(path);
  EXPECT_DOUBLE_EQ(p.certified(0), 1.20196866396);
  EXPECT_GT(RssAt(p, p.certified), 1000 * p.certified_rss);
  p.certified(0) = 0.20196866396;
  EXPECT_NEAR(RssAt(p, p.certified), p.certified_rss, 1e-8 * p.certified_rss);
}

TEST(Nist, RepositoryHoldsTheNineHardProblems) {
  std::vector<std::string> names;
  for (const std::string& f : RepoNistFiles()) names.push_back(ReadNistProblem(f).name);
  EXPECT_EQ(names, (std::vector<std::string>{"Bennett5", "BoxBOD", "Eckerle4", "Hahn1", "Lanczos1",
                                             "MGH09", "MGH10", "Rat43", "Thurber"}));
}

TEST(Nist, EveryProblemReachesTheCertifiedValuesFromBothStarts) {
  DVIO_REQUIRE_DATA(dir, "nist");
  std::vector<std::string> files = DatFiles(dir);
  EXPECT_EQ(files.size(), 18u);
  for (const std::string& f : RepoNistFiles()) files.push_back(f);
  std::set<std::string> names;
  for (const std::string& file : files) {
    NistProblem p = ReadNistProblem(file);
    names.insert(p.name);
    if (p.name == "Roszman1" && p.certified(0) == 1.20196866396) p.certified(0) = 0.20196866396;
    // Below N (eps max|y|)^2 x 1e6 the certified RSS is under the rounding of double-precision
    // residuals (Lanczos1: 1.4e-25), and its LRE measures rounding, not the solver.
    const double eps = std::numeric_limits<double>::epsilon();
    const double rounding_floor =
        1e6 * p.y.size() * std::pow(eps * p.y.cwiseAbs().maxCoeff(), 2);
    // Every certified vector reproduces the certified RSS with our model (formula check);
    // below the floor, the model at the 11-digit certified values reproduces the data to 8
    // digits (Lanczos1: RSS 4e-21 from the parameters' rounding alone).
    if (p.certified_rss > rounding_floor) {
      EXPECT_NEAR(RssAt(p, p.certified), p.certified_rss, 1e-6 * p.certified_rss) << p.name;
    } else {
      EXPECT_LE(RssAt(p, p.certified), 1e-16 * p.y.squaredNorm()) << p.name;
    }
    for (int start = 0; start < 2; ++start) {
      const NistResult r = SolveNist(p, start);
      EXPECT_TRUE(r.summary.converged) << p.name << " start " << start + 1 << ": "
                                       << r.summary.termination;
      EXPECT_GE(r.min_parameter_lre, 6.0) << p.name << " start " << start + 1 << "\n"
                                          << r.parameters.transpose() << "\n"
                                          << p.certified.transpose() << "\n"
                                          << r.summary.termination;
      if (p.certified_rss > rounding_floor) {
        EXPECT_GE(r.rss_lre, 6.0) << p.name << " start " << start + 1 << " rss " << r.rss
                                  << " certified " << p.certified_rss;
      } else {
        EXPECT_LE(r.rss, rounding_floor) << p.name << " start " << start + 1;
      }
    }
  }
  EXPECT_EQ(names.size(), 27u);
  for (const NistModelInfo& m : NistModels()) EXPECT_TRUE(names.count(m.name)) << m.name;
}

TEST(Nist, MalformedFilesNameFileAndLine) {
  DVIO_REQUIRE_DATA(misra, "nist/Misra1a.dat");
  std::ifstream in(misra);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string good = ss.str();
  const testing::TempDir dir;
  const std::string path = dir.Path("bad_nist.dat");
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    std::ofstream(path) << text;
    try {
      ReadNistProblem(path);
      ADD_FAILURE() << "accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  std::string bad = good;
  bad.replace(bad.find("10.07E0"), 7, "10.0x7E0");
  expect_error(bad, "/bad_nist.dat:61: data value");
  bad = good;
  bad.replace(bad.find("Misra1a  "), 7, "Nosuch1");
  expect_error(bad, "unknown NIST StRD model 'Nosuch1'");
  expect_error("hello\n", "no 'Dataset Name:' line");
}

}  // namespace
}  // namespace dvio
