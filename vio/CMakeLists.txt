dvio_add_library(dvio_vio vio DEPS dvio_frontend dvio_backend dvio_harness dvio_io dvio_graph)
