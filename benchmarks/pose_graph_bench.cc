// Pose-graph benchmark: dvio LM (CHOLMOD) vs Ceres LM (SPARSE_NORMAL_CHOLESKY, SuiteSparse)
// on the same FactorGraph (the SE-Sync chordal cost, solvers/pose_graph.h), the same
// initialization and the same tolerances, in the same run. Reports the final SE-Sync
// objective against the known optimum (../shared/data/posegraph/sesync_objective_values.csv),
// iterations, wall time (problem construction + solve, median of --repeats runs) and the
// time ratio dvio / Ceres.
//
//   build/bin/pose_graph_bench [--data DIR] [--repeats N] [--threads N] [dataset ...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "graph/block_sparse_system.h"
#include "io/g2o.h"
#include "solvers/ceres_bridge.h"
#include "solvers/optimizer.h"
#include "solvers/pose_graph.h"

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
  bool converged = false;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = DVIO_DEFAULT_DATA_DIR "/posegraph";
  int repeats = 3;
  bool verbose = false;
  bool orderings = false;
  bool reuse = true;
  std::string solver = "cholmod";
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) data = argv[++i];
    else if (a == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else if (a == "--verbose") verbose = true;
    else if (a == "--orderings") orderings = true;
    else if (a == "--no-reuse") reuse = false;
    else if (a == "--solver" && i + 1 < argc) solver = argv[++i];
    else if (a.rfind("--benchmark", 0) == 0) continue;  // tolerate Google Benchmark flags
    else names.push_back(a);
  }
  if (names.empty()) {
    names = {"sphere2500", "parking-garage", "cubicle", "torus3D", "smallGrid3D",
             "intel", "city10000", "manhattan"};
  }
  const auto optima = KnownOptima(data + "/sesync_objective_values.csv");
  OptimizerOptions options;  // defaults: ftol 1e-6, gtol 1e-10, ptol 1e-8, 100 iterations
  options.verbose = verbose;
  options.linear_solver = solver;
  options.reuse_factorization = reuse;
  std::printf("options: LM, function_tolerance %g, gradient_tolerance %g, parameter_tolerance %g, "
              "max_iterations %d, initial lambda %g; median of %d runs; 1 thread each\n",
              options.function_tolerance, options.gradient_tolerance, options.parameter_tolerance,
              options.max_iterations, options.initial_lambda, repeats);
  std::printf("| dataset | poses | edges | init | known f* | dvio f | dvio rel.err | dvio iters | "
              "dvio time [s] | ceres f | ceres rel.err | ceres iters | ceres time [s] | dvio/ceres |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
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
    Run dvio_run, ceres_run;
    std::vector<double> t_dvio, t_ceres;
    for (int r = 0; r < repeats; ++r) {
      {
        Values x = initial;
        const auto t0 = Clock::now();
        const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
        const OptimizerSummary s = Optimizer(p.graph, options, p.constant_keys).Optimize(&x);
        t_dvio.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        dvio_run.objective = SeSyncObjective(g, x);
        dvio_run.iterations = static_cast<int>(s.iterations.size());
        dvio_run.converged = s.converged;
      }
      {
        Values x = initial;
        const auto t0 = Clock::now();
        const PoseGraphProblem p = BuildPoseGraph(g, PoseGraphCost::kSeSync);
        OptimizerOptions ceres_options = options;
        ceres_options.linear_solver = "cholmod";
        ceres::Solver::Summary cs;
        const OptimizerSummary s = SolveWithCeres(p.graph, ceres_options, p.constant_keys, &x, &cs);
        if (verbose) std::printf("%s\n", cs.FullReport().c_str());
        t_ceres.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        ceres_run.objective = SeSyncObjective(g, x);
        ceres_run.iterations = static_cast<int>(s.iterations.size()) - 1;  // Ceres counts iteration 0
        ceres_run.converged = s.converged;
      }
    }
    dvio_run.time_s = Median(t_dvio);
    ceres_run.time_s = Median(t_ceres);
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
    std::printf("| %s | %zu | %zu | %s | %s | %.6g | %s | %d%s | %.3f | %.6g | %s | %d%s | %.3f | %.2f |\n",
                name.c_str(), g.VertexIds().size(), g.num_edges(), init_name, fs,
                dvio_run.objective, rel(dvio_run.objective).c_str(), dvio_run.iterations,
                dvio_run.converged ? "" : "*", dvio_run.time_s, ceres_run.objective,
                rel(ceres_run.objective).c_str(), ceres_run.iterations,
                ceres_run.converged ? "" : "*", ceres_run.time_s,
                dvio_run.time_s / ceres_run.time_s);
    std::fflush(stdout);
  }
  std::printf("(* = stopped by max_iterations, not by a convergence criterion; f* printed with 4 "
              "significant digits by SE-Sync, so |rel.err| < 5e-4 is 'at the optimum')\n");
  return 0;
}
