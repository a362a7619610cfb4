dvio_add_library(dvio_graph graph DEPS Eigen3::Eigen)
