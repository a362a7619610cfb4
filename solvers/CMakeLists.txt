dvio_add_library(dvio_solvers solvers DEPS dvio_graph dvio_cholmod Ceres::ceres)
