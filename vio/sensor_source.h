// Where a System's input comes from: one time-ordered stream of camera images and IMU
// samples (Basalt's model: the frontend and the backend consume queues, never files).
//
//   SensorSource   the seam a new dataset format implements (EuRoC ASL here; a rosbag or a
//                  TUM-VI/Kalibr folder later): its camera (and IMU) calibration and Next()
//                  events in time order, IMU first at equal timestamps, so the IMU up to a
//                  frame's time is always delivered before the frame.
//   EurocSource    an EuRoC ASL folder (io/euroc_dataset.h) with a [start, start+duration]
//                  window on the image timestamps; IMU samples are delivered from the last
//                  one before the first selected image to the first one after the last.
//
// A source decodes images (the System undistorts and corrects them). An event carries an
// `origin` ("<file>:<line>") so every message about an input item names where it came from.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvio/io/calibration.h"
#include "dvio/io/euroc_dataset.h"
#include "dvio/io/imu_data.h"
#include "dvio/io/rig_calibration.h"

namespace dvio {

struct SourceEvent {
  enum class Kind { kImu, kImage };
  Kind kind = Kind::kImu;
  int64_t t_ns = 0;    // sensor timestamp [ns]
  ImuSample imu;       // kImu
  cv::Mat image;       // kImage: the decoded raw image (8-bit mono as stored)
  std::string origin;  // e.g. "/data/mav0/cam0/data.csv:12" (for messages)
  double read_ms = 0.0;  // time the source spent reading/decoding it [ms]
};

// One input item a source dropped instead of failing (the per-item policy of issue 17):
// why (a short cause, the key of summary.yaml's skipped: counts) and the full message
// naming the item (file:line). An empty cause is a warning about an item that was kept
// (e.g. a float-notation timestamp accepted under allow_float_notation): logged, not counted.
struct SkippedItem {
  std::string cause;    // image_row, missing_image, unreadable_image, image_size, image_type, imu_row, ...; "" = kept
  std::string message;  // "<file>:<line>: what was wrong"
};

class SensorSource {
 public:
  virtual ~SensorSource() = default;
  // The input for messages and summary.yaml (e.g. the mav0 folder).
  virtual std::string Description() const = 0;
  virtual const CameraCalibration& camera() const = 0;
  // IMU noise and extrinsics, when the source has an IMU calibration.
  virtual std::optional<ImuCalibration> imu_calibration() const { return std::nullopt; }
  virtual bool has_imu() const = 0;
  // Images this source will deliver (0 if unknown, e.g. a live stream), and their time span.
  virtual size_t num_images() const = 0;
  virtual int64_t first_image_t_ns() const = 0;
  virtual int64_t last_image_t_ns() const = 0;
  // The next event in time order; false at the end. Throws (naming the item) on input it
  // cannot read.
  virtual bool Next(SourceEvent* event) = 0;
  // The items dropped since the last call (at opening and by Next), oldest first. A source
  // that never skips returns none.
  virtual std::vector<SkippedItem> TakeSkipped() { return {}; }
};

struct EurocSourceOptions {
  std::string camera = "cam0";
  double start_s = 0.0;     // skip this much from the first image [s]
  double duration_s = 0.0;  // deliver this much (0: to the end) [s]
  bool with_imu = true;     // false: no IMU events even if imu0 exists
  // Calibration replacing the folder's sensor.yaml files (dvio run --calib: a Kalibr
  // camchain for TUM-VI-style folders, which have none); unset: mav0/<camera>/sensor.yaml.
  std::optional<RigCalibration> rig;
  // false (default): a bad item (an image missing, undecodable, of the wrong size or type; a
  // malformed, duplicate or out-of-order csv row; a non-finite or out-of-order IMU row) is
  // dropped, reported through TakeSkipped and the run goes on (a dropped IMU row is a gap
  // the backend bridges). true: it is an error (ParseError naming file:line), as before.
  bool strict = false;
};

class EurocSource final : public SensorSource {
 public:
  // Opens `path` (a sequence folder or its mav0) with images required. Throws
  // std::invalid_argument if the window selects no image, std::runtime_error if there is
  // no camera calibration.
  EurocSource(const std::string& path, const EurocSourceOptions& options = {},
              const EurocOptions& euroc = EurocSource::DefaultEurocOptions());
  // The reader options EurocSource uses by default: images required, and every row policy
  // kSkip unless `strict`.
  static EurocOptions DefaultEurocOptions(bool strict);
  static EurocOptions DefaultEurocOptions() { return DefaultEurocOptions(false); }

  std::string Description() const override { return dataset_.mav0(); }
  const CameraCalibration& camera() const override;
  std::optional<ImuCalibration> imu_calibration() const override;
  bool has_imu() const override { return options_.with_imu && !dataset_.imu().empty(); }
  size_t num_images() const override { return selected_.size(); }
  int64_t first_image_t_ns() const override;
  int64_t last_image_t_ns() const override;
  bool Next(SourceEvent* event) override;
  std::vector<SkippedItem> TakeSkipped() override;

  const EurocDataset& dataset() const { return dataset_; }
  // The sequence's cam0/vignette.png if it exists (EuRoC-replay writes one), else "".
  std::string DefaultVignette() const;

 private:
  // Before dataset_: the reader's warning sink (set up in the constructor's initializer)
  // appends here while dataset_ is being read.
  std::shared_ptr<std::vector<SkippedItem>> skipped_ = std::make_shared<std::vector<SkippedItem>>();
  EurocDataset dataset_;
  EurocSourceOptions options_;
  RigCalibration rig_;  // options.rig, else the folder's
  std::vector<size_t> selected_;  // image indices in the window
  size_t next_image_ = 0;         // into selected_
  size_t next_imu_ = 0, imu_end_ = 0;  // IMU indices still to deliver: [next_imu_, imu_end_)
  // SourceEvent::origin texts built once (Next copies them into the caller's event, whose
  // string keeps its capacity: no allocation per IMU sample or image).
  std::string imu_origin_;           // ".../imu0/data.csv"
  std::string image_origin_prefix_;  // ".../cam0/data.csv:" (the CSV line follows)
};

}  // namespace dvio
