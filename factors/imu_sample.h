// One IMU measurement, the input of preintegration (factors/imu_preintegration.h); the
// readers that produce it are in io/imu_data.h.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace dvio {

struct ImuSample {
  int64_t t_ns = 0;                                    // sensor timestamp [ns]
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();  // angular rate w_RS_S [rad/s]
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();  // specific force a_RS_S [m/s^2]
};

}  // namespace dvio
