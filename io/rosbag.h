// EuRoC ROS1 bags (the `.bag` files EuRoC ships beside its ASL zips), read and written
// through Debian's librosbag-storage-dev (+ libroslz4-dev for LZ4 chunks; no ROS install,
// no message packages): messages are (de)serialized here, by their ROS wire format, from
// the raw bytes rosbag stores.
//
// Topics and types (EuRoC defaults, all configurable in RosbagTopics):
//   /cam0/image_raw  sensor_msgs/Image (mono8; 8UC1, bgr8/rgb8 are converted to gray)
//   /imu0            sensor_msgs/Imu   (angular_velocity [rad/s], linear_acceleration [m/s^2])
//   ground truth     geometry_msgs/TransformStamped or PoseStamped on `ground_truth` (the first
//                    topic of the list present in the bag), T_w_b; in EuRoC's bags the
//                    Vicon topic is the raw marker pose, not state_groundtruth_estimate0
// Timestamps are the messages' header stamps (sensor time), as EuRoC's ASL folders use.
// Bad input: a bag that cannot be opened, a message that does not parse or an image
// encoding that is not supported is a ParseError naming the bag, topic and message index.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvio/graph/se3.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"

namespace dvio {

struct RosbagTopics {
  std::string image = "/cam0/image_raw";
  std::string imu = "/imu0";
  // Candidates in order; the first one present is used (empty: no ground truth).
  std::vector<std::string> ground_truth = {"/ground_truth/pose", "/vicon/firefly_sbx/firefly_sbx"};
};

struct RosbagMessage {
  enum class Kind { kImu, kImage, kGroundTruth };
  Kind kind = Kind::kImu;
  int64_t t_ns = 0;   // header stamp [ns]
  ImuSample imu;      // kImu
  cv::Mat image;      // kImage, CV_8UC1
  SE3 T_w_b;          // kGroundTruth
  std::string origin;  // "<bag>:<topic>#<index>" for messages
};

// Streams the messages of the chosen topics in bag (receive-time) order.
class RosbagReader {
 public:
  RosbagReader(const std::string& bag_path, const RosbagTopics& topics = {}, bool decode_images = true);
  ~RosbagReader();
  RosbagReader(const RosbagReader&) = delete;
  RosbagReader& operator=(const RosbagReader&) = delete;

  // False at the end. Throws ParseError naming the message on input it cannot parse.
  bool Next(RosbagMessage* message);
  // Message counts per kind in the bag (from its index, without reading messages).
  size_t num_images() const { return num_images_; }
  size_t num_imu() const { return num_imu_; }
  size_t num_ground_truth() const { return num_ground_truth_; }
  const std::string& ground_truth_topic() const { return ground_truth_topic_; }  // empty: none
  // Receive times of the image messages [ns] (from the bag index; no message is read).
  const std::vector<int64_t>& image_receive_times() const { return image_times_; }
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  std::string ground_truth_topic_;
  size_t num_images_ = 0, num_imu_ = 0, num_ground_truth_ = 0;
  std::vector<int64_t> image_times_;
  bool decode_images_;
  size_t index_ = 0;
};

// What ConvertRosbagToAsl wrote.
struct RosbagConversion {
  size_t images = 0, imu = 0, ground_truth = 0;
  std::string mav0;
};
// Writes `out_dir`/mav0 (cam0/data/<t>.png + data.csv, imu0/data.csv, gt0/data.csv as ASL
// pose when the bag has ground truth). Assembled in mav0.partial and renamed when whole.
// Throws std::runtime_error if out_dir/mav0 exists.
RosbagConversion ConvertRosbagToAsl(const std::string& bag_path, const std::string& out_dir,
                                    const RosbagTopics& topics = {});

// Writes a bag with the images (mono8), IMU samples and ground-truth poses
// (geometry_msgs/TransformStamped on topics.ground_truth[0]) given; bag receive time =
// header stamp. `compression`: "none", "lz4" or "bz2". For tests and for users who need a
// bag from an ASL folder (dvio convert --to-bag).
struct RosbagWriteInput {
  std::vector<std::pair<int64_t, std::string>> images;  // (t_ns, PNG path), decoded on write
  std::vector<ImuSample> imu;
  std::vector<TrajectoryState> ground_truth;
};
void WriteEurocRosbag(const std::string& bag_path, const RosbagWriteInput& input, const RosbagTopics& topics = {},
                      const std::string& compression = "lz4");

}  // namespace dvio
