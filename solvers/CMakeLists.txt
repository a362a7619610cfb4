dvio_add_library(dvio_solvers solvers DEPS dvio_factors dvio_io dvio_graph SuiteSparse::CHOLMOD Ceres::ceres yaml-cpp)
