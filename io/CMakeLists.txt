dvio_add_library(dvio_io io DEPS dvio_graph yaml-cpp urdfdom::urdfdom_model opencv_core opencv_imgcodecs)
