// EuRoC MAV ASL folder reader (Burri et al., IJRR 2016, sec. 3 "dataset format"):
//   <seq>/mav0/cam0/{data.csv, data/<t>.png, sensor.yaml}   (cam1 likewise, optional)
//   <seq>/mav0/imu0/{data.csv, sensor.yaml}
//   <seq>/mav0/state_groundtruth_estimate0/data.csv, mav0/gt0/ or mav0/mocap0/ (TUM-VI) data.csv (optional)
//   <seq>/mav0/body.yaml                                                     (optional)
// Opening reads the small things (IMU, image list, ground truth, calibration) and checks
// that every listed image file exists; images are decoded only on request (LoadImage or
// the event stream), so a whole sequence is never held in memory.
//
// Bad input policy (ParseError naming file:line, or a logged skip under RowPolicy::kSkip):
//   data.csv rows malformed / out of order     -> options.image_rows, options.non_monotonic
//   listed image missing on disk                -> options.missing_image (checked at open)
//   listed image present but not decodable      -> options.unreadable_image (found on load;
//                                                  the event stream skips it under kSkip)
//   missing mav0, or no imu0 and no cam0        -> ParseError (always)
#pragma once

#include <opencv2/core.hpp>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "dvio/io/rig_calibration.h"

namespace dvio {

struct ImageEntry {
  int64_t t_ns = 0;
  std::string path;  // absolute or relative to the working directory
  int csv_line = 0;  // line in cam*/data.csv, for messages
};

struct EurocOptions {
  RowPolicy image_rows = RowPolicy::kError;        // malformed cam*/data.csv rows
  RowPolicy non_monotonic = RowPolicy::kError;     // duplicate/decreasing image timestamps
  RowPolicy missing_image = RowPolicy::kError;     // listed image file does not exist
  RowPolicy unreadable_image = RowPolicy::kError;  // image exists but cannot be decoded
  TimestampParseOptions timestamps;                // for cam*/data.csv
  ImuReadOptions imu;                              // for imu0/data.csv
  TrajectoryReadOptions ground_truth;              // for the ground-truth csv
  bool require_images = false;  // ParseError if no camera folder (a VO run needs one)
  bool require_imu = false;     // ParseError if there is no imu0/data.csv
  WarningSink warn;             // skip warnings (default stderr)
};

// Reads a camera's image list (cam*/data.csv rows "timestamp [ns],filename") from `in`;
// `name` stands for the file in messages. Entries get path `image_dir`/filename (an
// absolute filename is a malformed row, options.image_rows); with
// `check_files` a listed file that does not exist is handled under options.missing_image.
// Skipped rows are counted (and their warnings kept) in `report` when given.
std::vector<ImageEntry> ReadImageList(std::istream& in, const std::string& name, const std::string& image_dir,
                                      const EurocOptions& options, ReadReport* report = nullptr,
                                      bool check_files = true);

class EurocDataset {
 public:
  // `path` is the sequence folder or its mav0 folder.
  explicit EurocDataset(const std::string& path, const EurocOptions& options = {});

  const std::string& mav0() const { return mav0_; }
  // Empty if the sequence has no imu0.
  const std::vector<ImuSample>& imu() const { return imu_; }
  // Camera folder names that have a data.csv, sorted ("cam0", "cam1").
  std::vector<std::string> CameraNames() const;
  // Image list of a camera (empty vector if there is no such camera).
  const std::vector<ImageEntry>& Images(const std::string& camera = "cam0") const;
  const std::optional<Trajectory>& ground_truth() const { return ground_truth_; }
  // Calibration from the sensor.yaml files (nullopt if no camera sensor.yaml).
  const std::optional<RigCalibration>& rig() const { return rig_; }
  // Rows skipped while opening (all files).
  const ReadReport& report() const { return report_; }
  const EurocOptions& options() const { return options_; }

  // Decodes image `index` of `camera` (cv::IMREAD_UNCHANGED: EuRoC is 8-bit mono; through
  // png_decoder.h's fast path, same pixels).
  // Throws ParseError naming data.csv:line and the image path if it cannot be decoded.
  cv::Mat LoadImage(size_t index, const std::string& camera = "cam0") const;

 private:
  std::string mav0_;
  EurocOptions options_;
  std::vector<ImuSample> imu_;
  std::map<std::string, std::vector<ImageEntry>> images_;
  std::map<std::string, std::string> image_csv_;  // camera -> its data.csv path
  std::optional<Trajectory> ground_truth_;
  std::optional<RigCalibration> rig_;
  ReadReport report_;
};

// One IMU sample or one image, in time order (IMU first at equal timestamps, so the IMU
// up to a frame's time is always delivered before the frame).
struct SensorEvent {
  enum class Kind { kImu, kImage };
  Kind kind = Kind::kImu;
  int64_t t_ns = 0;
  size_t index = 0;                   // into dataset.imu() or dataset.Images(camera)
  const ImuSample* imu = nullptr;     // kImu
  const ImageEntry* image = nullptr;  // kImage
  cv::Mat pixels;                     // kImage with decode_images
};

class EurocEventStream {
 public:
  EurocEventStream(const EurocDataset& dataset, const std::string& camera = "cam0", bool decode_images = true);
  // Next event; false at the end. Under options.unreadable_image == kSkip an image that
  // fails to decode is skipped (logged, counted in skipped_images()).
  bool Next(SensorEvent* event);
  int skipped_images() const { return skipped_images_; }

 private:
  const EurocDataset& dataset_;
  std::string camera_;
  bool decode_;
  const std::vector<ImageEntry>& images_;
  size_t next_imu_ = 0, next_image_ = 0;
  int skipped_images_ = 0;
};

}  // namespace dvio
