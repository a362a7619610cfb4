// Pose-graph solving: CHOLMOD vs dense, dvio vs the Ceres bridge, chordal factors'
// Jacobians, initializations, and the g2o reader's errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/block_sparse_system.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/ceres_bridge.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"
#include "tests/support/factor_checks.h"
#include "tests/support/test_data.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

double MaxPoseDifference(const Values& a, const Values& b) {
  double worst = 0;
  for (const auto& [key, v] : a) {
    worst = std::max(worst, Local(v, b.variable(key)).cwiseAbs().maxCoeff());
  }
  return worst;
}

OptimizerOptions Tight(const std::string& solver) {
  OptimizerOptions o;
  o.linear_solver = solver;
  o.max_iterations = 200;
  o.function_tolerance = 1e-14;
  o.parameter_tolerance = 1e-14;
  o.gradient_tolerance = 1e-12;
  return o;
}

TEST(ChordalFactor, JacobiansSE3AndSE2) {
  Values v;
  v.Insert(X(0), SE3::Exp((SE3::Tangent() << 0.3, -0.2, 0.9, 1, 2, -3).finished()));
  v.Insert(X(1), SE3::Exp((SE3::Tangent() << -1.3, 0.5, 0.1, -2, 0.5, 1).finished()));
  const SE3 m = SE3::Exp((SE3::Tangent() << 0.2, 0.1, -0.4, 0.3, -1, 2).finished());
  ChordalBetweenFactor3 f3(X(0), X(1), m, {10.0, 3.0});
  testing::ExpectJacobiansOk(f3, v, 6, 1.0);
  Values v2;
  v2.Insert(X(0), SE2(0.7, Eigen::Vector2d(1, -2)));
  v2.Insert(X(1), SE2(-2.5, Eigen::Vector2d(-0.5, 3)));
  ChordalBetweenFactor2 f2(X(0), X(1), SE2(1.1, Eigen::Vector2d(0.4, -0.3)), {5.0, 2.0});
  testing::ExpectJacobiansOk(f2, v2, 6, 1.0);
}

TEST(ChordalFactor, CostIsSeSyncObjective) {
  DVIO_REQUIRE_DATA(path, "posegraph/tinyGrid3D.g2o");
  const G2oGraph g = ReadG2o(path);
  const Values x = RandomlyPerturbed(InitialEstimate(g, PoseGraphInit::kFile), 0.3, 7);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  EXPECT_NEAR(p.graph.Error(x), SeSyncObjective(g, x), 1e-9 * SeSyncObjective(g, x));
}

// A random SE3 loop with priors and a Huber kernel: small, exercises every code path.
struct Loop {
  FactorGraph graph;
  Values initial;
};
Loop MakeLoop(int n, bool robust) {
  Loop loop;
  std::vector<SE3> truth;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    truth.push_back(SE3(SO3::Exp(Eigen::Vector3d(0, 0, a)), Eigen::Vector3d(5 * std::cos(a), 5 * std::sin(a), 0.1 * i)));
  }
  auto kernel = robust ? MakeRobustKernel("huber", 1.0) : nullptr;
  Eigen::VectorXd sig(6);
  sig << 0.01, 0.02, 0.01, 0.1, 0.05, 0.1;
  // Noisy measurements (deterministic), one gross outlier for the kernel.
  auto noisy = [&](const SE3& T, int k) {
    SE3::Tangent d = SE3::Tangent::Zero();
    for (int r = 0; r < 6; ++r) d(r) = 0.02 * std::sin(17.0 * k + 3.0 * r);
    if (k == 5) d(3) = 2.0;
    return T.Retract(d);
  };
  int k = 0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    loop.graph.Emplace<BetweenFactor<SE3>>(X(i), X(j), noisy(truth[i].inverse() * truth[j], k++),
                                           NoiseModel::Diagonal(sig), kernel);
    if (i % 3 == 0 && i + 3 < n) {
      loop.graph.Emplace<BetweenFactor<SE3>>(X(i), X(i + 3),
                                             noisy(truth[i].inverse() * truth[i + 3], k++),
                                             NoiseModel::Diagonal(sig), kernel);
    }
  }
  loop.graph.Emplace<PriorFactor<SE3>>(X(0), truth[0], NoiseModel::Isotropic(6, 0.01));
  loop.graph.Emplace<PriorFactor<Eigen::Vector3d>>(L(0), Eigen::Vector3d(1, 2, 3),
                                                   NoiseModel::Isotropic(3, 0.5));
  loop.graph.Emplace<BetweenFactor<Eigen::Vector3d>>(L(0), L(1), Eigen::Vector3d(0, 1, 0),
                                                     NoiseModel::Isotropic(3, 0.1));
  for (int i = 0; i < n; ++i) loop.initial.Insert(X(i), truth[i]);
  loop.initial.Insert(L(0), Eigen::Vector3d::Zero());
  loop.initial.Insert(L(1), Eigen::Vector3d::Zero());
  loop.initial = RandomlyPerturbed(loop.initial, 0.2, 3);
  return loop;
}

TEST(LinearSolvers, CholmodAndDenseAgreeOnTheNormalEquations) {
  const Loop loop = MakeLoop(20, true);
  BlockSparseSystem system(loop.graph, loop.initial);
  system.Linearize(loop.initial);
  const Eigen::MatrixXd H = system.DenseHessian();
  // The dense H equals J^T J summed from the factors directly.
  EXPECT_GT(H.norm(), 0);
  Eigen::VectorXd x_dense(system.dim()), x_chol(system.dim());
  auto dense = MakeLinearSolver("dense");
  auto chol = MakeLinearSolver("cholmod");
  ASSERT_EQ(dense->Analyze(system.pattern()), LinearSolverStatus::kOk);
  ASSERT_EQ(chol->Analyze(system.pattern()), LinearSolverStatus::kOk);
  for (int rep = 0; rep < 2; ++rep) {  // the symbolic analysis is reused
    ASSERT_EQ(dense->Factorize(system.hessian_values().data()), LinearSolverStatus::kOk);
    ASSERT_EQ(chol->Factorize(system.hessian_values().data()), LinearSolverStatus::kOk) << chol->message();
    dense->Solve(system.rhs().data(), x_dense.data());
    chol->Solve(system.rhs().data(), x_chol.data());
    EXPECT_LE((x_dense - x_chol).norm(), 1e-9 * x_dense.norm());
    EXPECT_LE((H * x_chol - system.rhs()).norm(), 1e-9 * system.rhs().norm());
  }
  // A singular matrix is reported, not solved.
  std::vector<double> zero(system.hessian_values().size(), 0.0);
  EXPECT_EQ(chol->Factorize(zero.data()), LinearSolverStatus::kNotPositiveDefinite);
  EXPECT_NE(dense->Factorize(zero.data()), LinearSolverStatus::kOk);
}

TEST(Optimizer, CholmodDenseAndCeresReachTheSameOptimumOnARobustLoop) {
  const Loop loop = MakeLoop(30, true);
  for (auto algorithm : {OptimizerOptions::Algorithm::kLevenbergMarquardt,
                         OptimizerOptions::Algorithm::kGaussNewton}) {
    Values a = loop.initial, b = loop.initial, c = loop.initial;
    OptimizerOptions oa = Tight("cholmod"), ob = Tight("dense");
    oa.algorithm = ob.algorithm = algorithm;
    const auto sa = Optimizer(loop.graph, oa).Optimize(&a);
    const auto sb = Optimizer(loop.graph, ob).Optimize(&b);
    EXPECT_TRUE(sa.converged) << sa.Report();
    EXPECT_LT(sa.final_cost, sa.initial_cost);
    EXPECT_LE(std::abs(sa.final_cost - sb.final_cost), 1e-9 * sa.final_cost);
    EXPECT_LE(MaxPoseDifference(a, b), 1e-6);
    SolveWithCeres(loop.graph, Tight("cholmod"), {}, &c);
    EXPECT_LE(std::abs(sa.final_cost - loop.graph.Error(c)), 1e-7 * sa.final_cost);
    EXPECT_LE(MaxPoseDifference(a, c), 1e-5);
  }
}

TEST(Optimizer, OptionsRoundTripThroughYaml) {
  OptimizerOptions o;
  o.algorithm = OptimizerOptions::Algorithm::kGaussNewton;
  o.max_iterations = 17;
  o.function_tolerance = 3e-9;
  const testing::TempDir dir;
  const std::string path = dir.Path("optimizer_options.yaml");
  SaveOptimizerOptions(o, path);
  const OptimizerOptions r = LoadOptimizerOptions(path);
  EXPECT_EQ(r.algorithm, o.algorithm);
  EXPECT_EQ(r.max_iterations, 17);
  EXPECT_DOUBLE_EQ(r.function_tolerance, 3e-9);
  { std::ofstream(path) << "max_iterations: 3\nbogus_option: 1\n"; }
  try {
    LoadOptimizerOptions(path);
    ADD_FAILURE() << "unknown option accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("optimizer_options.yaml:2"), std::string::npos) << e.what();
  }
  // From memory (the fuzz target's path): same keys, errors name the given file and line.
  std::istringstream in("max_iterations: 5\nalgorithm: [\n");
  try {
    LoadOptimizerOptions(in, "mem.yaml", OptimizerOptions());
    ADD_FAILURE() << "malformed YAML accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("mem.yaml:", 0), 0u) << e.what();
  }
  // tests/fuzz/optimizer_options_fuzz: any linear_solver string was accepted (and written
  // back as it came, control bytes included); an unknown name is an error at load.
  std::istringstream bad_solver("algorithm: lm\nlinear_solver: de0e-1\n");
  try {
    LoadOptimizerOptions(bad_solver, "mem.yaml", OptimizerOptions());
    ADD_FAILURE() << "unknown linear solver accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mem.yaml:2: key 'linear_solver': unknown linear solver 'de0e-1'"), std::string::npos) << e.what();
  }
  // The same fuzzer: function_tolerance: +.INF loaded and was written as "inf", which does
  // not load again; a non-finite value is an error at load, naming file, line and key.
  for (const char* text : {"algorithm: lm\n\nfunction_tolerance: +.INF\n", "algorithm: lm\n\npcg_forcing_max: .nan\n"}) {
    std::istringstream inf(text);
    try {
      LoadOptimizerOptions(inf, "mem.yaml", OptimizerOptions());
      ADD_FAILURE() << "non-finite option accepted: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("mem.yaml:3:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos) << e.what();
    }
  }
  std::istringstream variant("linear_solver: cholmod_supernodal_amd\n");
  EXPECT_EQ(LoadOptimizerOptions(variant, "mem.yaml", OptimizerOptions()).linear_solver, "cholmod_supernodal_amd");
  std::istringstream ok("max_iterations: 5\n");
  EXPECT_EQ(LoadOptimizerOptions(ok, "mem.yaml", OptimizerOptions()).max_iterations, 5);
  EXPECT_THROW(LoadOptimizerOptions(std::string("/nonexistent/dvio.yaml")), std::runtime_error);
}

TEST(CeresBridge, ManifoldsMatchTheRetraction) {
  SE3Manifold m;
  const SE3 T = SE3::Exp((SE3::Tangent() << 0.4, -1.0, 2.0, 1, 2, 3).finished());
  const std::vector<double> x = ToAmbient(T);
  const SE3::Tangent d = (SE3::Tangent() << 0.1, 0.2, -0.3, 0.5, -0.5, 0.2).finished();
  double xp[7];
  m.Plus(x.data(), d.data(), xp);
  const SE3 expected = T.Retract(d);
  EXPECT_LE(Local(Variable(expected), FromAmbient(Variable(T), xp)).norm(), 1e-12);
  double back[6];
  m.Minus(xp, x.data(), back);
  EXPECT_LE((Eigen::Map<SE3::Tangent>(back) - d).norm(), 1e-10);
  // PlusJacobian against differences, and P^+ P = I.
  double P[42], Pinv[42];
  m.PlusJacobian(x.data(), P);
  SE3Manifold::PlusJacobianPseudoInverse(x.data(), Pinv);
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> Pm(P);
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> Pi(Pinv);
  EXPECT_LE((Pi * Pm - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-12);
  for (int k = 0; k < 6; ++k) {
    double xpp[7], xmm[7];
    SE3::Tangent e = SE3::Tangent::Zero();
    e(k) = 1e-6;
    m.Plus(x.data(), e.data(), xpp);
    e(k) = -1e-6;
    m.Plus(x.data(), e.data(), xmm);
    for (int r = 0; r < 7; ++r) EXPECT_NEAR((xpp[r] - xmm[r]) / 2e-6, Pm(r, k), 1e-8);
  }
}

// dvio LM (CHOLMOD and dense) and the Ceres bridge on real pose graphs from the files' own
// initial vertices.
double CompareOnDataset(const std::string& path, bool with_dense) {
  const G2oGraph g = ReadG2o(path);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  const Values init = InitialEstimate(g, PoseGraphInit::kFile);
  OptimizerOptions o;
  o.function_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.max_iterations = 200;
  Values a = init;
  const auto sa = Optimizer(p.graph, o, p.constant_keys).Optimize(&a);
  EXPECT_TRUE(sa.converged) << sa.Report();
  Values c = init;
  const auto sc = SolveWithCeres(p.graph, o, p.constant_keys, &c);
  const double fa = SeSyncObjective(g, a), fc = SeSyncObjective(g, c);
  EXPECT_LE(std::abs(fa - fc), 1e-6 * fa) << "dvio " << fa << " ceres " << fc;
  EXPECT_LE(MaxPoseDifference(a, c), 1e-3);  // flat valleys (garage: f* = 1.26)
  if (with_dense) {
    Values b = init;
    o.linear_solver = "dense";
    const auto sb = Optimizer(p.graph, o, p.constant_keys).Optimize(&b);
    EXPECT_LE(std::abs(sa.final_cost - sb.final_cost), 1e-9 * sa.final_cost);
    EXPECT_LE(MaxPoseDifference(a, b), 1e-6);
  }
  return fa;
}

TEST(PoseGraph, SmallGrid3DDvioCeresAndDenseAgree) {
  DVIO_REQUIRE_DATA(path, "posegraph/smallGrid3D.g2o");
  CompareOnDataset(path, true);
}

TEST(PoseGraph, ParkingGarageDvioAndCeresAgree) {
  DVIO_REQUIRE_DATA(path, "posegraph/parking-garage.g2o");
  // ... at SE-Sync's optimum (printed with 4 digits).
  EXPECT_NEAR(CompareOnDataset(path, false), 1.263, 0.0005 * 1.263 + 0.0005);
}

TEST(PoseGraph, ChordalInitializationIsNearTheOptimumOnTinyGrid) {
  DVIO_REQUIRE_DATA(path, "posegraph/smallGrid3D.g2o");
  const G2oGraph g = ReadG2o(path);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  Values opt = InitialEstimate(g, PoseGraphInit::kFile);
  Optimizer(p.graph, OptimizerOptions{}, p.constant_keys).Optimize(&opt);
  const Values chordal = InitialEstimate(g, PoseGraphInit::kChordal);
  const Values odom = InitialEstimate(g, PoseGraphInit::kOdometry);
  const double f_opt = SeSyncObjective(g, opt);
  EXPECT_LT(SeSyncObjective(g, chordal), 2.0 * f_opt);
  EXPECT_GT(SeSyncObjective(g, odom), SeSyncObjective(g, chordal));
  Values x = chordal;
  Optimizer(p.graph, OptimizerOptions{}, p.constant_keys).Optimize(&x);
  EXPECT_NEAR(SeSyncObjective(g, x), f_opt, 1e-6 * f_opt);
}

TEST(PoseGraph, SE2WithoutVerticesUsesOdometry) {
  DVIO_REQUIRE_DATA(path, "posegraph/CSAIL.g2o");
  const G2oGraph g = ReadG2o(path);
  EXPECT_EQ(g.num_vertices(), 0u);
  EXPECT_THROW(InitialEstimate(g, PoseGraphInit::kFile), std::runtime_error);
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  Values x = InitialEstimate(g, PoseGraphInit::kOdometry);
  Optimizer(p.graph, OptimizerOptions{}, p.constant_keys).Optimize(&x);
  EXPECT_NEAR(SeSyncObjective(g, x), 31.70, 0.0005 * 31.70 + 0.005);
}

// ------------------------------------------------------------------ g2o I/O
void ExpectG2oError(const std::string& text, const std::string& needle) {
  const testing::TempDir dir;
  const std::string path = dir.Write("bad.g2o", text);
  try {
    ReadG2o(path);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.g2o"), std::string::npos) << e.what();
  }
}

const char* kV0 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
const char* kV1 = "VERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n";
const char* kInfo = " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n";

TEST(G2o, MalformedInputNamesFileLineAndExpectation) {
  ExpectG2oError(std::string(kV0) + "VERTEX_SE3:QUAT 1 0 0\n", ":2: VERTEX_SE3:QUAT: 4 fields, expected 9");
  ExpectG2oError(std::string(kV0) + "VERTEX_SE3:QUAT 1 0 0 x 0 0 0 1\n", ":2: VERTEX_SE3:QUAT: field 5 'x' is not a number");
  ExpectG2oError(std::string(kV0) + "VERTEX_SE3:QUAT 1 nan 0 0 0 0 0 1\n", ":2:");
  ExpectG2oError(std::string(kV0) + kV1 + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1" +
                     " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 -1\n",
                 ":3: information matrix is not positive definite");
  ExpectG2oError(std::string(kV0) + kV1 + "EDGE_SE3:QUAT 0 7 1 0 0 0 0 0 1" + kInfo,
                 ":3: edge names vertex 7");
  ExpectG2oError(std::string(kV0) + "VERTEX_XYZ 1 0 0 0\n", ":2: unknown record 'VERTEX_XYZ'");
  ExpectG2oError(std::string(kV0) + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 2\n", ":2: quaternion");
  ExpectG2oError(std::string(kV0) + "VERTEX_SE2 1 0 0 0\n", ":2: mixes 2D");
  ExpectG2oError(std::string(kV0) + kV0, ":2: duplicate vertex 0");
  ExpectG2oError("", "empty g2o file");
  EXPECT_THROW(ReadG2o("/nonexistent/file.g2o"), std::runtime_error);
}

TEST(G2o, WriteReadRoundTrip) {
  const std::string text = std::string(kV0) + kV1 +
                           "EDGE_SE3:QUAT 0 1 1 0.5 0 0.1 0 0 0.99498743710662" +
                           " 2 0.1 0 0 0 0 3 0 0 0 0 4 0 0 0 5 0 0 6 0 7\n";
  const testing::TempDir dir;
  const std::string path = dir.Write("rt.g2o", text);
  const G2oGraph g = ReadG2o(path);
  // [t, r] order in the file -> [r, t]: the file's I11 = 2 (x translation) lands at (3, 3).
  EXPECT_DOUBLE_EQ(g.edges3[0].information(3, 3), 2.0);
  EXPECT_DOUBLE_EQ(g.edges3[0].information(3, 4), 0.1);
  EXPECT_DOUBLE_EQ(g.edges3[0].information(0, 0), 5.0);
  const std::string out = dir.Path("rt_out.g2o");
  WriteG2o(g, out);
  const G2oGraph h = ReadG2o(out);
  EXPECT_LE((g.edges3[0].information - h.edges3[0].information).norm(), 1e-15);
  EXPECT_LE(Local(Variable(g.edges3[0].measured), Variable(h.edges3[0].measured)).norm(), 1e-15);
}

}  // namespace
}  // namespace dvio
