dvio_add_library(dvio_factors factors DEPS dvio_graph)
