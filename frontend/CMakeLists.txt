# dvio_solvers_core (not dvio_solvers): the trust-region core and the dense Schur complement,
# without CHOLMOD or Ceres; dvio_factors: MarginalPriorFactor (the photometric window prior).
dvio_add_library(dvio_frontend frontend DEPS dvio_graph dvio_factors dvio_solvers_core dvio_io opencv_core opencv_imgproc opencv_imgcodecs)
