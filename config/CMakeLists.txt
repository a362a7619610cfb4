# Bottom layer: the input error type (ParseError) and the declarative options pattern.
dvio_add_library(dvio_config config DEPS yaml-cpp Eigen3::Eigen)
