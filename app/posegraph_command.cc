// `dvio posegraph`: optimize a g2o pose graph with dvio's LM (CHOLMOD or dense) or the
// Ceres bridge, and print the iteration summary, `chi2: <value>` and, as the LAST line,
// `objective: <value>` (SE-Sync's objective, solvers/pose_graph.h).
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "dvio/config/options_yaml.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/ceres_bridge.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"

namespace dvio::app {
namespace {

struct PosegraphArgs {
  std::string input;
  std::string output;
  std::string solver = "cholmod";
  std::string init;      // empty: the file's vertices, or odometry if it has none
  std::string cost = "sesync";
  std::string options_yaml;
  int max_iterations = -1;
  bool allow_indefinite = false;
};

void RunPosegraph(const PosegraphArgs& a) {
  G2oReadOptions read_options;
  read_options.allow_indefinite_information = a.allow_indefinite;
  const G2oGraph g2o = ReadG2o(a.input, read_options);
  if (g2o.num_indefinite_information > 0) {
    std::printf("warning: %s: %d edges with information matrices that are not positive definite "
                "(first on line %d), accepted by --allow-indefinite-information\n",
                a.input.c_str(), g2o.num_indefinite_information, g2o.indefinite_lines[0]);
  }
  PoseGraphInit init;
  if (a.init.empty()) {
    init = g2o.num_vertices() > 0 ? PoseGraphInit::kFile : PoseGraphInit::kOdometry;
  } else {
    init = ParsePoseGraphInit(a.init);
  }
  Values values = InitialEstimate(g2o, init);
  const PoseGraphProblem problem = BuildPoseGraph(g2o, ParsePoseGraphCost(a.cost));
  OptimizerOptions options;
  if (!a.options_yaml.empty()) options = LoadOptimizerOptions(a.options_yaml);
  if (a.max_iterations >= 0) options.max_iterations = a.max_iterations;
  std::printf("posegraph: %s, %zu poses, %zu edges, init %s, cost %s, solver %s\n",
              a.input.c_str(), g2o.VertexIds().size(), g2o.num_edges(),
              init == PoseGraphInit::kFile ? "file" : init == PoseGraphInit::kOdometry ? "odometry" : "chordal",
              a.cost.c_str(), a.solver.c_str());
  std::printf("initial objective: %.10g\n", SeSyncObjective(g2o, values));
  OptimizerSummary summary;
  if (a.solver == "ceres") {
    summary = SolveWithCeres(problem.graph, options, problem.constant_keys, &values);
  } else if (a.solver == "cholmod" || a.solver == "dense") {
    options.linear_solver = a.solver;
    summary = Optimizer(problem.graph, options, problem.constant_keys).Optimize(&values);
  } else {
    throw std::invalid_argument("--solver must be cholmod, dense or ceres, not '" + a.solver + "'");
  }
  std::cout << summary.Report() << std::endl;
  if (!a.output.empty()) {
    G2oGraph out = g2o;
    StorePoses(values, &out);
    WriteG2o(out, a.output);
    std::printf("wrote %s\n", a.output.c_str());
  }
  std::printf("chi2: %.10g\n", G2oChi2(g2o, values));
  std::printf("objective: %.10g\n", SeSyncObjective(g2o, values));
}

}  // namespace

void RegisterPosegraphCommand(CLI::App& app) {
  auto args = std::make_shared<PosegraphArgs>();
  auto* cmd = app.add_subcommand("posegraph", "Optimize a g2o pose graph (SE-Sync objective)");
  cmd->add_option("--input", args->input, "g2o file (VERTEX_SE3:QUAT/EDGE_SE3:QUAT or SE2)")
      ->required();
  cmd->add_option("--output", args->output, "write the optimized graph here (g2o)");
  cmd->add_option("--solver", args->solver, "cholmod (default), dense or ceres");
  cmd->add_option("--init", args->init,
                  "odometry or chordal (default: the file's vertices, odometry if none)");
  cmd->add_option("--cost", args->cost,
                  "sesync (default: SE-Sync's chordal objective) or g2o (full information)");
  cmd->add_option("--options", args->options_yaml, "optimizer options YAML (solvers/optimizer.h)");
  AddPrintConfigFlag(cmd, [] { return OptionsHelp<OptimizerOptions>("dvio posegraph --options (solvers/optimizer.h)"); });
  cmd->add_option("--max-iterations", args->max_iterations, "override max_iterations");
  cmd->add_flag("--allow-indefinite-information", args->allow_indefinite,
                "accept non-positive-definite information matrices (cubicle.g2o has some; "
                "the SE-Sync cost uses only kappa and tau)");
  cmd->callback([args] { RunPosegraph(*args); });
}

}  // namespace dvio::app
