// `dvio convert`: between EuRoC ROS1 bags and ASL folders (io/rosbag.h; Debian's
// librosbag-storage-dev, no ROS install).
//   dvio convert --bag IN.bag --out DIR [--image-topic T] [--imu-topic T] [--gt-topic T]
//       writes DIR/mav0 (cam0 PNGs + data.csv, imu0/data.csv, gt0/data.csv if the bag has
//       a pose topic). Calibration is not in EuRoC bags: pass `dvio run --calib` or copy
//       the sequence's sensor.yaml files into DIR/mav0/<sensor>/.
//   dvio convert --dataset ASL_DIR --to-bag OUT.bag [--compression lz4|bz2|none]
//       writes a bag (/cam0/image_raw mono8, /imu0, the ground truth as
//       geometry_msgs/TransformStamped on /ground_truth/pose).
#include <cstdio>
#include <filesystem>

#include "app/commands.h"
#include "dvio/io/euroc_dataset.h"
#include "dvio/io/rosbag.h"

namespace dvio::app {
namespace {

struct ConvertArgs {
  std::string bag, out, dataset, to_bag, compression = "lz4";
  std::string image_topic = "/cam0/image_raw", imu_topic = "/imu0", gt_topic;
};

void RunConvert(const ConvertArgs& a) {
  RosbagTopics topics;
  topics.image = a.image_topic;
  topics.imu = a.imu_topic;
  if (!a.gt_topic.empty()) topics.ground_truth = {a.gt_topic};
  if (!a.bag.empty()) {
    if (a.out.empty()) throw std::invalid_argument("convert --bag needs --out DIR");
    const RosbagConversion c = ConvertRosbagToAsl(a.bag, a.out, topics);
    std::printf("images: %zu\nimu_samples: %zu\nground_truth_poses: %zu\nwrote: %s\n", c.images, c.imu,
                c.ground_truth, c.mav0.c_str());
    return;
  }
  if (a.dataset.empty() || a.to_bag.empty()) {
    throw std::invalid_argument("convert: give --bag IN.bag --out DIR, or --dataset ASL_DIR --to-bag OUT.bag");
  }
  EurocOptions euroc;
  euroc.require_images = true;
  const EurocDataset dataset(a.dataset, euroc);
  RosbagWriteInput input;
  for (const ImageEntry& e : dataset.Images("cam0")) input.images.emplace_back(e.t_ns, e.path);
  input.imu = dataset.imu();
  if (dataset.ground_truth()) input.ground_truth = dataset.ground_truth()->states;
  WriteEurocRosbag(a.to_bag, input, topics, a.compression);
  std::printf("images: %zu\nimu_samples: %zu\nground_truth_poses: %zu\nwrote: %s\n", input.images.size(),
              input.imu.size(), input.ground_truth.size(), a.to_bag.c_str());
}

}  // namespace

void RegisterConvertCommand(CLI::App& app) {
  auto args = std::make_shared<ConvertArgs>();
  CLI::App* cmd =
      app.add_subcommand("convert", "Convert a EuRoC ROS1 bag to an ASL folder (--bag --out) or back (--dataset --to-bag)");
  cmd->add_option("--bag", args->bag, "ROS1 bag to read")->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "ASL folder to write (DIR/mav0)");
  cmd->add_option("--dataset", args->dataset, "ASL folder to write as a bag")->check(CLI::ExistingDirectory);
  cmd->add_option("--to-bag", args->to_bag, "bag to write");
  cmd->add_option("--compression", args->compression, "bag chunk compression: lz4, bz2, none")
      ->check(CLI::IsMember({"lz4", "bz2", "none"}))
      ->capture_default_str();
  cmd->add_option("--image-topic", args->image_topic, "sensor_msgs/Image topic")->capture_default_str();
  cmd->add_option("--imu-topic", args->imu_topic, "sensor_msgs/Imu topic")->capture_default_str();
  cmd->add_option("--gt-topic", args->gt_topic,
                  "ground-truth pose topic (TransformStamped/PoseStamped; default: /ground_truth/pose, else "
                  "EuRoC's Vicon topic /vicon/firefly_sbx/firefly_sbx)");
  cmd->callback([args] { RunConvert(*args); });
}

}  // namespace dvio::app
