// A ROS1 bag (EuRoC's .bag files, io/rosbag.h) as a SensorSource: `dvio run --dataset X.bag
// --calib camchain-imucam.yaml` streams images and IMU straight from the bag, no ASL folder
// in between. Bags carry no calibration, so a rig (Kalibr camchain) is required.
#pragma once

#include "dvio/io/rig_calibration.h"
#include "dvio/io/rosbag.h"
#include "dvio/vio/sensor_source.h"

namespace dvio {

class RosbagSource final : public SensorSource {
 public:
  RosbagSource(const std::string& bag_path, const RigCalibration& rig, const RosbagTopics& topics = {},
               const std::string& camera = "cam0", bool with_imu = true);
  std::string Description() const override { return reader_.path(); }
  const CameraCalibration& camera() const override { return rig_.Camera(camera_); }
  std::optional<ImuCalibration> imu_calibration() const override { return rig_.imu; }
  bool has_imu() const override { return with_imu_ && reader_.num_imu() > 0; }
  size_t num_images() const override { return reader_.num_images(); }
  // From the bag index (receive times, within a few ms of the header stamps).
  int64_t first_image_t_ns() const override;
  int64_t last_image_t_ns() const override;
  bool Next(SourceEvent* event) override;

 private:
  RosbagReader reader_;
  RigCalibration rig_;
  std::string camera_;
  bool with_imu_;
};

// True if `path` names a ROS1 bag file (a regular file ending in .bag).
bool IsRosbagPath(const std::string& path);

}  // namespace dvio
