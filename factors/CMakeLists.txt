# Factors need only the graph (Eigen): the IMU readers and ImuParams' YAML loaders are in io/,
# the IMU consistency evaluation in benchmarks/harness/.
dvio_add_library(dvio_factors factors DEPS dvio_config dvio_graph)
