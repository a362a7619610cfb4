dvio_add_library(dvio_synth synth DEPS dvio_camera dvio_io dvio_graph opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
