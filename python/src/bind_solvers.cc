// Gauss-Newton / Levenberg-Marquardt (solvers/optimizer.h) with the per-iteration summary,
// g2o files (io/g2o.h) and pose-graph problems built from them (solvers/pose_graph.h).
#include "bindings.h"
#include "dvio/io/g2o.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/pose_graph.h"

namespace dvio::python {

void BindSolvers(py::module_& m) {
  using O = OptimizerOptions;
  py::class_<O> options(m, "OptimizerOptions", "Levenberg-Marquardt / Gauss-Newton options (solvers/optimizer.h).");
  py::enum_<O::Algorithm>(options, "Algorithm")
      .value("LEVENBERG_MARQUARDT", O::Algorithm::kLevenbergMarquardt)
      .value("GAUSS_NEWTON", O::Algorithm::kGaussNewton);
  options.def(py::init<>())
      .def_readwrite("algorithm", &O::algorithm)
      .def_readwrite("linear_solver", &O::linear_solver, "'cholmod' or 'dense'")
      .def_readwrite("max_iterations", &O::max_iterations)
      .def_readwrite("function_tolerance", &O::function_tolerance)
      .def_readwrite("gradient_tolerance", &O::gradient_tolerance)
      .def_readwrite("parameter_tolerance", &O::parameter_tolerance)
      .def_readwrite("initial_lambda", &O::initial_lambda)
      .def_readwrite("min_lambda", &O::min_lambda)
      .def_readwrite("max_lambda", &O::max_lambda)
      .def_readwrite("min_gain_ratio", &O::min_gain_ratio)
      .def_readwrite("min_diagonal", &O::min_diagonal)
      .def_readwrite("max_diagonal", &O::max_diagonal)
      .def_readwrite("verbose", &O::verbose)
      .def_readwrite("reuse_factorization", &O::reuse_factorization)
      .def_readwrite("step_extension", &O::step_extension)
      .def_readwrite("max_step_extension", &O::max_step_extension)
      .def_readwrite("pcg_max_iterations", &O::pcg_max_iterations)
      .def_readwrite("pcg_cost_fraction", &O::pcg_cost_fraction)
      .def_readwrite("pcg_relative_tolerance", &O::pcg_relative_tolerance)
      .def_readwrite("pcg_forcing_max", &O::pcg_forcing_max)
      .def_readwrite("stationarity_tolerance", &O::stationarity_tolerance,
                     "a step / cost stop is 'converged' only below this residual-Jacobian cosine")
      .def_readwrite("zero_cost_fraction", &O::zero_cost_fraction)
      .def_readwrite("max_step_growth", &O::max_step_growth)
      .def_readwrite("max_relative_step", &O::max_relative_step)
      .def_readwrite("relative_step_floor", &O::relative_step_floor)
      .def_readwrite("geodesic_acceleration", &O::geodesic_acceleration)
      .def_readwrite("max_acceleration_ratio", &O::max_acceleration_ratio)
      .def_readwrite("acceleration_difference_step", &O::acceleration_difference_step);
  m.def("load_optimizer_options", [](const std::string& path) { return LoadOptimizerOptions(path); },
        py::arg("yaml_path"));
  m.def("save_optimizer_options", &SaveOptimizerOptions, py::arg("options"), py::arg("yaml_path"));

  using I = IterationSummary;
  py::class_<I>(m, "IterationSummary")
      .def_readonly("iteration", &I::iteration)
      .def_readonly("cost", &I::cost, "before the step")
      .def_readonly("cost_change", &I::cost_change)
      .def_readonly("gradient_max_norm", &I::gradient_max_norm)
      .def_readonly("step_norm", &I::step_norm)
      .def_readonly("lambda_", &I::lambda)
      .def_readonly("gain_ratio", &I::gain_ratio)
      .def_readonly("step_accepted", &I::step_accepted)
      .def_readonly("pcg_iterations", &I::pcg_iterations)
      .def_readonly("factorized", &I::factorized)
      .def_readonly("step_scale", &I::step_scale)
      .def_readonly("stationarity", &I::stationarity)
      .def_readonly("accelerated", &I::accelerated)
      .def_readonly("iteration_time_s", &I::iteration_time_s)
      .def_readonly("cumulative_time_s", &I::cumulative_time_s)
      .def("__str__", &OptimizerSummary::Line);
  py::class_<OptimizerSummary>(m, "OptimizerSummary")
      .def_readonly("iterations", &OptimizerSummary::iterations)
      .def_readonly("initial_cost", &OptimizerSummary::initial_cost)
      .def_readonly("final_cost", &OptimizerSummary::final_cost)
      .def_readonly("num_linearizations", &OptimizerSummary::num_linearizations)
      .def_readonly("num_factorizations", &OptimizerSummary::num_factorizations)
      .def_readonly("converged", &OptimizerSummary::converged)
      .def_readonly("termination", &OptimizerSummary::termination)
      .def_readonly("total_time_s", &OptimizerSummary::total_time_s)
      .def("report", &OptimizerSummary::Report)
      .def("__str__", &OptimizerSummary::Report);

  py::class_<Optimizer>(m, "Optimizer",
                        "Optimizer(graph, options=OptimizerOptions(), constant_keys=set()); "
                        "optimize(values) works in place and returns the OptimizerSummary.")
      .def(py::init<const FactorGraph&, O, std::set<Key>>(), py::arg("graph"), py::arg("options") = O(),
           py::arg("constant_keys") = std::set<Key>(), py::keep_alive<1, 2>())
      .def("optimize", &Optimizer::Optimize, py::arg("values"), py::call_guard<py::gil_scoped_release>());

  py::class_<G2oEdge3>(m, "G2oEdge3")
      .def_readonly("i", &G2oEdge3::i)
      .def_readonly("j", &G2oEdge3::j)
      .def_readonly("measured", &G2oEdge3::measured)
      .def_readonly("information", &G2oEdge3::information, "[rotation, translation] order")
      .def_readonly("line", &G2oEdge3::line);
  py::class_<G2oEdge2>(m, "G2oEdge2")
      .def_readonly("i", &G2oEdge2::i)
      .def_readonly("j", &G2oEdge2::j)
      .def_readonly("measured", &G2oEdge2::measured)
      .def_readonly("information", &G2oEdge2::information, "[theta, x, y] order")
      .def_readonly("line", &G2oEdge2::line);
  py::class_<G2oGraph>(m, "G2oGraph", "A g2o pose-graph file as read (io/g2o.h).")
      .def(py::init<>())
      .def_readonly("dim", &G2oGraph::dim)
      .def_readwrite("poses3", &G2oGraph::poses3)
      .def_readwrite("poses2", &G2oGraph::poses2)
      .def_readonly("edges3", &G2oGraph::edges3)
      .def_readonly("edges2", &G2oGraph::edges2)
      .def_readonly("path", &G2oGraph::path)
      .def("num_edges", &G2oGraph::num_edges)
      .def("num_vertices", &G2oGraph::num_vertices)
      .def("vertex_ids", &G2oGraph::VertexIds);
  m.def("read_g2o",
        [](const std::string& path, bool allow_indefinite) {
          G2oReadOptions o;
          o.allow_indefinite_information = allow_indefinite;
          return ReadG2o(path, o);
        },
        py::arg("path"), py::arg("allow_indefinite_information") = false);
  m.def("write_g2o", &WriteG2o, py::arg("graph"), py::arg("path"));

  py::class_<PoseGraphProblem>(m, "PoseGraphProblem")
      .def_readonly("graph", &PoseGraphProblem::graph)
      .def_readonly("constant_keys", &PoseGraphProblem::constant_keys, "the gauge: the first vertex")
      .def_readonly("anchor", &PoseGraphProblem::anchor);
  m.def("build_pose_graph",
        [](const G2oGraph& g, const std::string& cost) { return BuildPoseGraph(g, ParsePoseGraphCost(cost)); },
        py::arg("g2o"), py::arg("cost") = "sesync",
        "'sesync' (SE-Sync's chordal objective) or 'g2o' (BetweenFactor with the file's information). Keys X(id).");
  m.def("initial_estimate",
        [](const G2oGraph& g, const std::string& init) { return InitialEstimate(g, ParsePoseGraphInit(init)); },
        py::arg("g2o"), py::arg("init") = "odometry", "'file', 'odometry' or 'chordal'");
  m.def("sesync_objective", &SeSyncObjective, py::arg("g2o"), py::arg("values"));
  m.def("g2o_chi2", &G2oChi2, py::arg("g2o"), py::arg("values"));
  m.def("store_poses", &StorePoses, py::arg("values"), py::arg("g2o"), "Copies the poses into g2o's vertices.");
}

}  // namespace dvio::python
