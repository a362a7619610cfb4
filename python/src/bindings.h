// The Python module dvio._core is bound in several translation units (pybind11 files are
// slow to compile; split, they build in parallel and rebuild alone). module.cc calls each
// Bind* in dependency order: a type is registered before a signature uses it.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace dvio::python {

namespace py = pybind11;

void BindGeometry(py::module_& m);   // Key, SO3, SE3, SE2          (bind_geometry.cc)
void BindGraph(py::module_& m);      // Values, noise, kernels, Factor, FactorGraph,
                                     // Jacobian checker, CustomFactor (bind_graph.cc)
void BindFactors(py::module_& m);    // Prior/Between, IMU, RelativePose (bind_factors.cc)
void BindSolvers(py::module_& m);    // Optimizer, g2o, pose graphs   (bind_solvers.cc)
void BindIoEval(py::module_& m);     // trajectories, IMU csv, ATE/RPE (bind_io_eval.cc)
void BindSystem(py::module_& m);     // running the VO system on a dataset (bind_system.cc)

}  // namespace dvio::python
