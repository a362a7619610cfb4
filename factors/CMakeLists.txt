# dvio_io: EuRoC IMU/ground-truth readers and the sensor.yaml noise loader (imu_params.cc);
# yaml-cpp: Kalibr imu.yaml and the ImuParams options file.
dvio_add_library(dvio_factors factors DEPS dvio_graph dvio_io yaml-cpp)
