# dvio_solvers_core (not dvio_solvers): the trust-region core and the dense Schur complement,
# without CHOLMOD or Ceres; dvio_factors: MarginalPriorFactor (the photometric window prior);
# dvio_camera: the camera models.
dvio_add_library(dvio_frontend frontend DEPS dvio_camera dvio_graph dvio_factors dvio_solvers_core dvio_io opencv_core opencv_imgproc opencv_imgcodecs)
