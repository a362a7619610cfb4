#include "dvio/vio/system.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>

#include "dvio/frontend/camera_from_calibration.h"

namespace dvio {

void ValidateSystemOptions(const SystemOptions& options) {
  if (options.mode != "vo") {
    throw std::invalid_argument("mode '" + options.mode + "': only 'vo' (monocular visual odometry) exists in this build");
  }
  if (options.pinhole_width <= 0 || options.pinhole_height <= 0) {
    throw std::invalid_argument("pinhole size " + std::to_string(options.pinhole_width) + "x" +
                                std::to_string(options.pinhole_height) + ": must be positive");
  }
}

System::System(const SystemOptions& options, const CameraCalibration& camera,
               const PhotometricCalibration& photometric, RunSink* sink)
    : options_(options), calibration_(camera), sink_(sink) {
  ValidateSystemOptions(options_);
  if (!sink_) throw std::invalid_argument("System: no sink");
  source_camera_ = MakeCameraModel(calibration_);
  preprocessor_ = std::make_unique<ImagePreprocessor>(*source_camera_, options_.pinhole_width,
                                                      options_.pinhole_height, photometric);
  vo_ = std::make_unique<VisualOdometry>(preprocessor_->target(), options_.frontend);
  T_b_c_ = calibration_.T_b_c;
  T_c_b_ = T_b_c_.inverse();
}

System::~System() = default;

SE3 System::BodyPose(const SE3& T_w_c) const {
  // World = the first body frame: T_w_b = T_b_c T_c0_c T_c_b.
  return T_b_c_ * T_w_c * T_c_b_;
}

void System::AddImu(const ImuSample& /*sample*/) {}

void System::AddImage(int64_t t_ns, const cv::Mat& raw, const std::string& origin, double read_ms) {
  if (finished_) throw std::logic_error("System::AddImage after Finish");
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat img = preprocessor_->Process(raw);
  const auto t1 = std::chrono::steady_clock::now();
  const FrameOutput f = vo_->AddFrame(t_ns, img);
  const auto t2 = std::chrono::steady_clock::now();
  const double ms_pre = read_ms + std::chrono::duration<double, std::milli>(t1 - t0).count();
  const double ms_track = std::chrono::duration<double, std::milli>(t2 - t1).count();
  sum_frontend_ms_ += ms_track;
  FrameRecord record;
  record.id = records_.size();
  record.t_ns = t_ns;
  record.origin = origin;
  record.total_ms = ms_pre + ms_track;
  record.stages_ms = {{"preprocess_ms", ms_pre}, {"frontend_ms", ms_track}};
  records_.push_back(std::move(record));

  const bool restarted = f.detail.rfind("restarted", 0) == 0;
  if (f.state == "lost" || f.state == "initialized" || restarted ||
      (f.state != last_state_ && f.state == "initializing")) {
    std::ostringstream line;
    line << "t_ns " << t_ns << " (" << origin << "): " << f.state << (f.detail.empty() ? "" : ": " + f.detail);
    sink_->OnEvent(line.str(), f.state != "initializing");
  }
  last_state_ = f.state;
  EmitSettled(vo_->first_unsettled_frame());
}

void System::EmitSettled(size_t upto) {
  const std::vector<FrameOutput>& frames = vo_->frames();
  for (; emitted_ < upto; ++emitted_) {
    const FrameOutput& f = frames[emitted_];
    FrameRecord& r = records_[emitted_];
    r.has_pose = f.has_pose;
    if (f.has_pose) {
      r.T_w_b = BodyPose(f.T_w_c);
      ++frames_with_pose_;
    }
    r.is_keyframe = f.is_keyframe;
    r.state = f.state;
    r.detail = f.detail;
    r.tracking = f.tracking;
    r.num_active = f.num_active;
    r.num_immature = f.num_immature;
    r.num_reference = f.num_reference;
    sink_->OnFrame(r);
  }
}

RunSummary System::Finish(const std::string& ended_early) {
  if (finished_) throw std::logic_error("System::Finish called twice");
  finished_ = true;
  EmitSettled(vo_->frames().size());
  const std::vector<FrameOutput>& frames = vo_->frames();
  std::string not_initialized;
  if (vo_->num_initializations() == 0) {
    not_initialized = frames.empty() ? std::string("no frames") : frames.back().detail;
    if (not_initialized.find("parallax") != std::string::npos) {
      not_initialized = "the camera did not move enough for monocular initialization: " + not_initialized;
    }
    sink_->OnEvent("never initialized: " + not_initialized, false);
  } else if (!frames.empty() && frames.back().state == "initializing") {
    sink_->OnEvent("end of data while re-initializing: " + frames.back().detail, false);
  }
  // Final keyframe poses (the window's last estimates) and the map with final depths.
  std::vector<KeyframeRecord> keyframes;
  for (const KeyframePose& k : vo_->KeyframePoses()) keyframes.push_back({k.id, k.frame, k.t_ns, BodyPose(k.T_w_c)});
  sink_->OnKeyframes(keyframes);
  const std::vector<MapPoint> map = vo_->MapPoints();
  if (!map.empty()) {
    std::vector<MapPointRecord> pts;
    for (const MapPoint& p : map) {
      pts.push_back({T_b_c_ * p.p_w, static_cast<uint8_t>(std::clamp(static_cast<int>(p.intensity), 0, 255)),
                     p.host_keyframe, p.depth});
    }
    sink_->OnMap(pts);
  }
  RunSummary s;
  s.counts["frames"] = static_cast<int64_t>(frames.size());
  s.counts["frames_with_pose"] = frames_with_pose_;
  s.counts["keyframes"] = vo_->num_keyframes();
  s.counts["initializations"] = vo_->num_initializations();
  s.counts["tracking_losses"] = vo_->num_losses();
  s.counts["map_points"] = static_cast<int64_t>(map.size());
  std::string losses;
  for (const FrameOutput& f : frames) {
    if (f.state == "lost") losses += (losses.empty() ? "" : "; ") + std::to_string(f.t_ns) + ": " + f.detail;
  }
  s.results["losses"] = losses.empty() ? "none" : losses;
  s.results["initialized"] = vo_->num_initializations() > 0 ? "true" : "false";
  if (!not_initialized.empty()) s.results["not_initialized_reason"] = not_initialized;
  s.results["camera_source_model"] = source_camera_->Name();
  const double ms_per_frame = frames.empty() ? 0.0 : sum_frontend_ms_ / static_cast<double>(frames.size());
  s.results["ms_per_frame_frontend"] = std::to_string(ms_per_frame);
  if (!ended_early.empty()) s.results["ended_early"] = ended_early;
  s.exit_status = "ok";
  s.message = vo_->num_initializations() > 0 ? "" : "not initialized: " + not_initialized;
  sink_->OnFinish(s);
  return s;
}

}  // namespace dvio
