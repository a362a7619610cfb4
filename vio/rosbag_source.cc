// RosbagSource; see rosbag_source.h.
#include "dvio/vio/rosbag_source.h"

#include <chrono>
#include <filesystem>

namespace dvio {

RosbagSource::RosbagSource(const std::string& bag_path, const RigCalibration& rig, const RosbagTopics& topics,
                           const std::string& camera, bool with_imu)
    : reader_(bag_path, topics), rig_(rig), camera_(camera), with_imu_(with_imu) {
  rig_.Camera(camera_);  // throws naming the known cameras
  if (reader_.num_images() == 0) throw std::runtime_error(bag_path + ": no image on " + topics.image);
}

int64_t RosbagSource::first_image_t_ns() const { return reader_.image_receive_times().front(); }
int64_t RosbagSource::last_image_t_ns() const { return reader_.image_receive_times().back(); }

bool RosbagSource::Next(SourceEvent* event) {
  RosbagMessage m;
  for (;;) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!reader_.Next(&m)) return false;
    if (m.kind == RosbagMessage::Kind::kGroundTruth) continue;
    if (m.kind == RosbagMessage::Kind::kImu && !with_imu_) continue;
    event->kind = m.kind == RosbagMessage::Kind::kImu ? SourceEvent::Kind::kImu : SourceEvent::Kind::kImage;
    event->t_ns = m.t_ns;
    event->imu = m.imu;
    event->image = m.image;
    event->origin = m.origin;
    event->read_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return true;
  }
}

bool IsRosbagPath(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && std::filesystem::path(path).extension() == ".bag";
}

}  // namespace dvio
