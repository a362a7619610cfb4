// The dvio system: the per-frame loop a program, a test, the bench and the bindings drive
// the same way.
//
//   SensorSource --(AddImu / AddImage)--> System --(FrameRecord, events, map, summary)--> RunSink
//
// Per image: preprocessing (undistortion to the pinhole target, photometric correction;
// frontend/image_preprocessor.h), then the frontend (frontend/visual_odometry.h). Settled
// frames (their pose final) go to the sink in time order; frames the monocular initializer
// holds are emitted once it succeeds (or gives up on them).
//
// Mode "vo": monocular direct VO, world = the first frame's body frame, arbitrary scale.
//
// Frames get ids 0, 1, 2, ... in input order (FrameRecord::id), the same ids the frontend
// uses (FrameOutput index).
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "dvio/frontend/camera_model.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/photometric_calibration.h"
#include "dvio/frontend/visual_odometry.h"
#include "dvio/io/calibration.h"
#include "dvio/io/imu_data.h"
#include "dvio/vio/run_sink.h"

namespace dvio {

struct SystemOptions {
  std::string mode = "vo";  // "vo": monocular direct visual odometry
  int pinhole_width = 640;  // undistorted pinhole target size [px]
  int pinhole_height = 480;
  VisualOdometryOptions frontend;
};

// Throws std::invalid_argument naming the option if `options` is not usable.
void ValidateSystemOptions(const SystemOptions& options);

class System {
 public:
  // `camera`: the source camera's calibration (model, intrinsics, T_b_c); `sink` receives
  // the outputs and must outlive the System.
  System(const SystemOptions& options, const CameraCalibration& camera, const PhotometricCalibration& photometric,
         RunSink* sink);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  const SystemOptions& options() const { return options_; }
  const CameraModel& source_camera() const { return *source_camera_; }
  const PinholeCamera& camera() const { return preprocessor_->target(); }  // the frontend's pinhole
  const VisualOdometry& frontend() const { return *vo_; }

  // One IMU sample (time order). Mode "vo" ignores it.
  void AddImu(const ImuSample& sample);
  // One raw image (the source camera's size and type), in time order. `origin` names the
  // input item in messages; `read_ms` is the time spent reading/decoding it (timing.csv).
  void AddImage(int64_t t_ns, const cv::Mat& raw, const std::string& origin, double read_ms = 0.0);
  // End of input: emits the remaining frames and the map, then the summary (returned and
  // given to the sink). Call once. `ended_early`: why the input ended before the source's end
  // (empty: it did not), recorded as results.ended_early.
  RunSummary Finish(const std::string& ended_early = "");

  size_t num_frames() const { return records_.size(); }

 private:
  void EmitSettled(size_t upto);
  SE3 BodyPose(const SE3& T_w_c) const;

  SystemOptions options_;
  CameraCalibration calibration_;
  std::unique_ptr<CameraModel> source_camera_;
  std::unique_ptr<ImagePreprocessor> preprocessor_;
  std::unique_ptr<VisualOdometry> vo_;
  RunSink* sink_;
  SE3 T_b_c_, T_c_b_;
  std::vector<FrameRecord> records_;  // per frame id: origin and timing until emitted
  size_t emitted_ = 0;
  int64_t frames_with_pose_ = 0;
  std::string last_state_;
  double sum_frontend_ms_ = 0.0;
  bool finished_ = false;
};

}  // namespace dvio
