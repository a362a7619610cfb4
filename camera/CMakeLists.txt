# Camera models (Eigen), reference calibrations (graph: SE3) and models from io's
# CameraCalibration: the layer below frontend/ and synth/.
dvio_add_library(dvio_camera camera DEPS dvio_io dvio_graph)
