// Pose-graph benchmark: dvio LM (CHOLMOD) vs Ceres LM (SPARSE_NORMAL_CHOLESKY, SuiteSparse)
// on the same FactorGraph (the SE-Sync chordal cost, solvers/pose_graph.h), the same
// initialization and the same tolerances, in the same run. Reports the final SE-Sync
// objective against the known optimum (../shared/data/posegraph/sesync_objective_values.csv),
// iterations, wall time (problem construction + solve, median of --repeats runs) and the
// time ratio dvio / Ceres.
//
//   build/bin/pose_graph_bench [--data DIR] [--repeats N] [--options FILE.yaml] [--verbose]
//                              [--no-reuse] [--solver NAME] [--orderings] [--factor-timing]
//                              [--openmp]
//                              [dataset ...]
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "dvio/graph/block_sparse_system.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/ceres_bridge.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"

namespace {

using namespace dvio;
using Clock = std::chrono::steady_clock;

std::map<std::string, double> KnownOptima(const std::string& csv) {
  std::map<std::string, double> out;
  std::ifstream in(csv);
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) { header = false; continue; }
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string t; std::getline(ss, t, ',');) f.push_back(t);
    if (f.size() >= 6) out[f[5]] = std::stod(f[4]);
  }
  return out;
}

struct Run {
  double objective = 0;
  int iterations = 0;
  double time_s = 0;
  double cpu_s = 0;
  int factorizations = 0;
  int pcg_iterations = 0;
  bool converged = false;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double ProcessSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double ThreadSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Per linear-solver variant: analysis, numeric factorization and solve times (thread CPU
// time, minimum over `repeats`) of the LM system at the initial estimate.
void FactorTiming(const std::string& name, const G2oGraph& g, const Values& initial,
                  int repeats) {
  double t0 = ThreadSeconds();
  const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
  const double t_build = ThreadSeconds() - t0;
  t0 = ThreadSeconds();
  BlockSparseSystem system(p.graph, initial, p.constant_keys);
  const double t_system = ThreadSeconds() - t0;
  t0 = ThreadSeconds();
  system.Linearize(initial);
  const double t_linearize = ThreadSeconds() - t0;
  t0 = ThreadSeconds();
  const double cost = system.Cost(initial);
  const double t_cost = ThreadSeconds() - t0;
  std::printf("  %s BuildPoseGraph %.4f s, BlockSparseSystem %.4f s, Linearize %.4f s, Cost %.4f s "
              "(%.6g)\n", name.c_str(), t_build, t_system, t_linearize, t_cost, cost);
  std::vector<double> damped = system.hessian_values();
  for (int pos : system.diagonal_positions()) damped[pos] *= 1.0 + 1e-4;
  struct Variant {
    const char* label;
    CholmodOptions o;
  };
  std::vector<Variant> variants;
  auto add = [&](const char* label, auto&& edit) {
    CholmodOptions o;
    edit(o);
    variants.push_back({label, o});
  };
  add("auto", [](CholmodOptions&) {});
  add("simplicial", [](CholmodOptions& o) { o.factorization = "simplicial"; });
  add("supernodal", [](CholmodOptions& o) { o.factorization = "supernodal"; });
  add("super_amd", [](CholmodOptions& o) { o.factorization = "supernodal"; o.ordering = "amd"; });
  add("super_metis", [](CholmodOptions& o) { o.factorization = "supernodal"; o.ordering = "metis"; });
  add("super_nesdis", [](CholmodOptions& o) { o.factorization = "supernodal"; o.ordering = "nesdis"; });
  add("super_relax12", [](CholmodOptions& o) {
    o.factorization = "supernodal"; o.nrelax = {12, 36, 96}; });
  add("super_relax24", [](CholmodOptions& o) {
    o.factorization = "supernodal"; o.nrelax = {24, 64, 128}; });
  add("super_relax24z", [](CholmodOptions& o) {
    o.factorization = "supernodal"; o.nrelax = {24, 64, 128}; o.zrelax = {0.9, 0.2, 0.1}; });
  add("super_relax48z", [](CholmodOptions& o) {
    o.factorization = "supernodal"; o.nrelax = {48, 96, 192}; o.zrelax = {0.9, 0.3, 0.15}; });
  add("super_nd50", [](CholmodOptions& o) { o.factorization = "supernodal"; o.nd_small = 50; });
  add("super_nd800", [](CholmodOptions& o) { o.factorization = "supernodal"; o.nd_small = 800; });
  // Interleaved rounds (variant after variant) so that load changes hit all variants alike.
  const size_t nv = variants.size();
  std::vector<std::unique_ptr<CholmodSolver>> solvers;
  std::vector<double> t_analyze(nv), t_fact(nv, 1e30), t_solve(nv, 1e30);
  for (size_t k = 0; k < nv; ++k) {
    solvers.push_back(std::make_unique<CholmodSolver>(variants[k].o));
    const double t0 = ThreadSeconds();
    solvers[k]->Analyze(system.pattern());
    t_analyze[k] = ThreadSeconds() - t0;
  }
  std::vector<double> x(system.dim());
  for (int r = 0; r < repeats; ++r) {
    for (size_t k = 0; k < nv; ++k) {
      double t0 = ThreadSeconds();
      solvers[k]->Factorize(damped.data());
      t_fact[k] = std::min(t_fact[k], ThreadSeconds() - t0);
      t0 = ThreadSeconds();
      solvers[k]->Solve(system.rhs().data(), x.data());
      t_solve[k] = std::min(t_solve[k], ThreadSeconds() - t0);
    }
  }
  double t_mult = 1e30;
  {
    std::vector<double> y(system.dim());
    const std::vector<double> xin(system.rhs().data(), system.rhs().data() + system.dim());
    for (int r = 0; r < repeats; ++r) {
      const double t0 = ThreadSeconds();
      system.MultiplySymmetric(damped.data(), xin.data(), y.data());
      t_mult = std::min(t_mult, ThreadSeconds() - t0);
    }
  }
  std::printf("  %s H*x product %.5f s\n", name.c_str(), t_mult);
  for (size_t k = 0; k < nv; ++k) {
    std::printf("  %s %-16s nnz(L) %.3g flops %.3g analyze %.4f factorize %.4f solve %.5f "
                "F/S %.1f est %.1f\n", name.c_str(), variants[k].label, solvers[k]->factor_nnz(),
                solvers[k]->factor_flops(), t_analyze[k], t_fact[k], t_solve[k],
                t_fact[k] / t_solve[k], solvers[k]->SolvesPerFactorization());
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  // One thread each, for real: Debian's CHOLMOD 3.0 runs the zeroing loops of its supernodal
  // factorization (both solvers') as OpenMP regions with a compiled-in num_threads(4), which
  // OMP_NUM_THREADS does not override and which costs the solver that factorizes more often
  // (Ceres) far more under load. libgomp reads OMP_THREAD_LIMIT at load time, so the
  // benchmark re-executes itself with OMP_THREAD_LIMIT=1 unless it is set (--openmp: keep).
  bool keep_openmp = false;
  for (int i = 1; i < argc; ++i) keep_openmp = keep_openmp || std::string(argv[i]) == "--openmp";
  if (!keep_openmp && std::getenv("OMP_THREAD_LIMIT") == nullptr) {
    setenv("OMP_THREAD_LIMIT", "1", 1);
    execv("/proc/self/exe", argv);
    std::perror("pose_graph_bench: re-exec with OMP_THREAD_LIMIT=1 failed; continuing");
  }
  std::string data = DVIO_DEFAULT_DATA_DIR "/posegraph";
  int repeats = 3;
  bool verbose = false;
  bool orderings = false;
  bool factor_timing = false;
  bool reuse = true;
  std::string solver = "cholmod";
  std::string options_file;
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) data = argv[++i];
    else if (a == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else if (a == "--verbose") verbose = true;
    else if (a == "--orderings") orderings = true;
    else if (a == "--factor-timing") factor_timing = true;
    else if (a == "--no-reuse") reuse = false;
    else if (a == "--openmp") continue;
    else if (a == "--solver" && i + 1 < argc) solver = argv[++i];
    else if (a == "--options" && i + 1 < argc) options_file = argv[++i];
    else if (a.rfind("--benchmark", 0) == 0) continue;  // tolerate Google Benchmark flags
    else names.push_back(a);
  }
  if (names.empty()) {
    names = {"sphere2500", "parking-garage", "cubicle", "torus3D", "smallGrid3D",
             "intel", "city10000", "manhattan"};
  }
  const auto optima = KnownOptima(data + "/sesync_objective_values.csv");
  // Defaults: ftol 1e-6, gtol 1e-10, ptol 1e-8, 100 iterations; --options FILE.yaml
  // (solvers/optimizer.h keys) for experiments. The tolerances, iteration limit and damping
  // go to Ceres as well.
  OptimizerOptions options = options_file.empty() ? OptimizerOptions() : LoadOptimizerOptions(options_file);
  options.verbose = verbose;
  options.linear_solver = solver;
  options.reuse_factorization = reuse;
  std::printf("options: LM, function_tolerance %g, gradient_tolerance %g, parameter_tolerance %g, "
              "max_iterations %d, initial lambda %g; median of %d runs; 1 thread each "
              "(Ceres num_threads 1, OMP_THREAD_LIMIT=%s)\n",
              options.function_tolerance, options.gradient_tolerance, options.parameter_tolerance,
              options.max_iterations, options.initial_lambda, repeats,
              std::getenv("OMP_THREAD_LIMIT") ? std::getenv("OMP_THREAD_LIMIT") : "unset");
  std::printf("| dataset | poses | edges | init | known f* | dvio f | dvio rel.err | dvio iters | "
              "dvio time [s] | ceres f | ceres rel.err | ceres iters | ceres time [s] | dvio/ceres | "
              "cpu dvio/ceres | dvio fact+pcg |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : names) {
    const std::string file = name + ".g2o";
    G2oGraph g;
    try {
      G2oReadOptions ro;
      ro.allow_indefinite_information = true;  // cubicle.g2o (SE-Sync accepts it too)
      g = ReadG2o(data + "/" + file, ro);
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s |\n", name.c_str(), e.what());
      continue;
    }
    PoseGraphInit init = g.num_vertices() > 0 ? PoseGraphInit::kFile : PoseGraphInit::kOdometry;
    if (name == "torus3D") init = PoseGraphInit::kChordal;
    const char* init_name = init == PoseGraphInit::kFile ? "file" : init == PoseGraphInit::kOdometry ? "odometry" : "chordal";
    const Values initial = InitialEstimate(g, init);
    if (orderings) {
      const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
      BlockSparseSystem system(p.graph, initial, p.constant_keys);
      for (const char* o : {"cholmod_amd", "cholmod_metis", "cholmod_nesdis", "cholmod"}) {
        auto solver = MakeLinearSolver(o);
        solver->Analyze(system.pattern());
        auto* c = static_cast<CholmodSolver*>(solver.get());
        std::printf("  %s: %s nnz(L) %.3g flops %.3g\n", name.c_str(), o, c->factor_nnz(), c->factor_flops());
      }
      continue;
    }
    if (factor_timing) {
      FactorTiming(name, g, initial, repeats);
      continue;
    }
    Run dvio_run, ceres_run;
    std::vector<double> t_dvio, t_ceres, c_dvio, c_ceres;
    for (int r = 0; r < repeats; ++r) {
      {
        Values x = initial;
        const auto t0 = Clock::now();
        const double c0 = ProcessSeconds();
        const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
        const OptimizerSummary s = Optimizer(p.graph, options, p.constant_keys).Optimize(&x);
        t_dvio.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        c_dvio.push_back(ProcessSeconds() - c0);
        dvio_run.factorizations = s.num_factorizations;
        dvio_run.pcg_iterations = 0;
        for (const auto& it : s.iterations) dvio_run.pcg_iterations += it.pcg_iterations + it.pcg_wasted_iterations;
        dvio_run.objective = SeSyncObjective(g, x);
        dvio_run.iterations = static_cast<int>(s.iterations.size());
        dvio_run.converged = s.converged;
      }
      {
        Values x = initial;
        const auto t0 = Clock::now();
        const double c0 = ProcessSeconds();
        const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
        OptimizerOptions ceres_options = options;
        ceres_options.linear_solver = "cholmod";
        ceres::Solver::Summary cs;
        const OptimizerSummary s = SolveWithCeres(p.graph, ceres_options, p.constant_keys, &x, &cs);
        if (verbose) std::printf("%s\n", cs.FullReport().c_str());
        t_ceres.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        c_ceres.push_back(ProcessSeconds() - c0);
        ceres_run.factorizations = static_cast<int>(s.iterations.size()) - 1;
        ceres_run.objective = SeSyncObjective(g, x);
        ceres_run.iterations = static_cast<int>(s.iterations.size()) - 1;  // Ceres counts iteration 0
        ceres_run.converged = s.converged;
      }
    }
    dvio_run.time_s = Median(t_dvio);
    ceres_run.time_s = Median(t_ceres);
    dvio_run.cpu_s = *std::min_element(c_dvio.begin(), c_dvio.end());
    ceres_run.cpu_s = *std::min_element(c_ceres.begin(), c_ceres.end());
    const auto it = optima.find(file);
    const double fstar = it == optima.end() ? 0.0 : it->second;
    auto rel = [&](double f) {
      char b[32];
      if (fstar > 0) std::snprintf(b, sizeof(b), "%.2e", (f - fstar) / fstar);
      else std::snprintf(b, sizeof(b), "n/a");
      return std::string(b);
    };
    char fs[32];
    if (fstar > 0) std::snprintf(fs, sizeof(fs), "%.4g", fstar); else std::snprintf(fs, sizeof(fs), "n/a");
    std::printf("| %s | %zu | %zu | %s | %s | %.6g | %s | %d%s | %.3f | %.6g | %s | %d%s | %.3f | %.2f | "
                "%.2f | %d+%d |\n",
                name.c_str(), g.VertexIds().size(), g.num_edges(), init_name, fs,
                dvio_run.objective, rel(dvio_run.objective).c_str(), dvio_run.iterations,
                dvio_run.converged ? "" : "*", dvio_run.time_s, ceres_run.objective,
                rel(ceres_run.objective).c_str(), ceres_run.iterations,
                ceres_run.converged ? "" : "*", ceres_run.time_s,
                dvio_run.time_s / ceres_run.time_s, dvio_run.cpu_s / ceres_run.cpu_s,
                dvio_run.factorizations, dvio_run.pcg_iterations);
    std::fflush(stdout);
  }
  std::printf("(* = stopped by max_iterations, not by a convergence criterion; f* printed with 4 "
              "significant digits by SE-Sync, so |rel.err| < 5e-4 is 'at the optimum')\n");
  return 0;
}
