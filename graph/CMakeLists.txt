dvio_add_library(dvio_graph graph DEPS dvio_config Eigen3::Eigen)
