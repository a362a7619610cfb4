# dvio_solvers_core: the Eigen-only part of solvers/ (the one trust-region core and the dense
# Schur complement), all the frontend needs; dvio_solvers: the rest (sparse linear solvers
# with CHOLMOD, the Ceres bridge, Optimizer, marginalizer, pose graphs, NIST).
dvio_add_library(dvio_solvers_core solvers SOURCES trust_region.cc schur_complement.cc DEPS dvio_config dvio_graph)
dvio_add_library(dvio_solvers solvers EXCLUDE trust_region.cc schur_complement.cc
                 DEPS dvio_solvers_core dvio_factors dvio_io dvio_graph SuiteSparse::CHOLMOD Ceres::ceres yaml-cpp)
