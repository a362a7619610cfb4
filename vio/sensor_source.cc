#include "dvio/vio/sensor_source.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "dvio/graph/conventions.h"

namespace dvio {

EurocOptions EurocSource::DefaultEurocOptions(bool strict) {
  EurocOptions euroc;
  euroc.require_images = true;
  const RowPolicy policy = strict ? RowPolicy::kError : RowPolicy::kSkip;
  euroc.image_rows = euroc.non_monotonic = euroc.missing_image = euroc.unreadable_image = policy;
  euroc.imu.malformed = euroc.imu.non_finite = euroc.imu.non_monotonic = policy;
  return euroc;
}

namespace {

// The reader's skip warnings ("file:line: reason") sorted into causes.
std::string CauseOf(const std::string& message) {
  // Not a skip: an item accepted with a warning (a float-notation timestamp under
  // allow_float_notation, io/text_parsing.cc).
  if (message.find("; accepted as ") != std::string::npos) return "";
  const bool imu = message.find("imu0/data.csv") != std::string::npos;
  const bool gt = message.find("groundtruth") != std::string::npos || message.find("state_groundtruth") != std::string::npos ||
                  message.find("mocap0") != std::string::npos || message.find("leica0") != std::string::npos;
  if (imu) return "imu_row";
  if (gt) return "ground_truth_row";
  if (message.find("does not exist") != std::string::npos) return "missing_image";
  if (message.find("cannot be decoded") != std::string::npos) return "unreadable_image";
  return "image_row";
}

// `euroc` with its warning sinks feeding `skipped` (the caller's own sink still sees each).
EurocOptions WithSkipSink(EurocOptions euroc, const std::shared_ptr<std::vector<SkippedItem>>& skipped) {
  WarningSink user = euroc.warn;
  WarningSink user_imu = euroc.imu.warn;
  euroc.warn = [skipped, user](const std::string& message) {
    skipped->push_back({CauseOf(message), message});
    if (user) user(message);
  };
  euroc.imu.warn = [skipped, user_imu, user](const std::string& message) {
    const std::string cause = CauseOf(message);
    skipped->push_back({cause.empty() ? cause : "imu_row", message});
    if (user_imu) {
      user_imu(message);
    } else if (user) {
      user(message);
    }
  };
  return euroc;
}

}  // namespace

std::vector<SkippedItem> EurocSource::TakeSkipped() {
  std::vector<SkippedItem> out;
  out.swap(*skipped_);
  return out;
}

EurocSource::EurocSource(const std::string& path, const EurocSourceOptions& options, const EurocOptions& euroc)
    : dataset_(path, WithSkipSink(euroc, skipped_)), options_(options) {
  if (options_.rig) {
    rig_ = *options_.rig;
  } else if (dataset_.rig()) {
    rig_ = *dataset_.rig();
  } else {
    throw std::runtime_error(dataset_.mav0() + ": no " + options_.camera +
                             "/sensor.yaml calibration (a TUM-VI/Kalibr folder: pass --calib camchain-imucam.yaml)");
  }
  rig_.Camera(options_.camera);  // throws naming the known cameras if it is not there
  imu_origin_ = dataset_.mav0() + "/imu0/data.csv";
  image_origin_prefix_ = dataset_.mav0() + "/" + options_.camera + "/data.csv:";
  const std::vector<ImageEntry>& images = dataset_.Images(options_.camera);
  if (images.empty()) throw std::runtime_error(dataset_.mav0() + "/" + options_.camera + "/data.csv: no images");
  const int64_t t_first = images.front().t_ns;
  const int64_t t_begin = t_first + SecondsToNs(options_.start_s);
  const int64_t t_end = options_.duration_s > 0 ? t_begin + SecondsToNs(options_.duration_s) : INT64_MAX;
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].t_ns >= t_begin && images[i].t_ns <= t_end) selected_.push_back(i);
  }
  if (selected_.empty()) throw std::invalid_argument("--start/--duration select no image of " + dataset_.mav0());
  if (has_imu()) {
    const std::vector<ImuSample>& imu = dataset_.imu();
    const int64_t t0 = images[selected_.front()].t_ns, t1 = images[selected_.back()].t_ns;
    // From the last sample at or before the first image to the first at or after the last.
    auto first = std::upper_bound(imu.begin(), imu.end(), t0,
                                  [](int64_t t, const ImuSample& s) { return t < s.t_ns; });
    if (first != imu.begin()) --first;
    auto last = std::lower_bound(imu.begin(), imu.end(), t1,
                                 [](const ImuSample& s, int64_t t) { return s.t_ns < t; });
    if (last != imu.end()) ++last;
    next_imu_ = static_cast<size_t>(first - imu.begin());
    imu_end_ = static_cast<size_t>(last - imu.begin());
  }
}

const CameraCalibration& EurocSource::camera() const { return rig_.Camera(options_.camera); }

std::optional<ImuCalibration> EurocSource::imu_calibration() const { return rig_.imu; }

int64_t EurocSource::first_image_t_ns() const { return dataset_.Images(options_.camera)[selected_.front()].t_ns; }

int64_t EurocSource::last_image_t_ns() const { return dataset_.Images(options_.camera)[selected_.back()].t_ns; }

std::string EurocSource::DefaultVignette() const {
  const std::string path = dataset_.mav0() + "/" + options_.camera + "/vignette.png";
  return std::filesystem::exists(path) ? path : std::string();
}

bool EurocSource::Next(SourceEvent* event) {
  const std::vector<ImageEntry>& images = dataset_.Images(options_.camera);
  const bool have_image = next_image_ < selected_.size();
  const bool have_imu = next_imu_ < imu_end_;
  if (!have_image && !have_imu) return false;
  const std::vector<ImuSample>& imu = dataset_.imu();
  if (have_imu && (!have_image || imu[next_imu_].t_ns <= images[selected_[next_image_]].t_ns)) {
    event->kind = SourceEvent::Kind::kImu;
    event->imu = imu[next_imu_];
    event->t_ns = event->imu.t_ns;
    event->image = cv::Mat();
    event->origin = imu_origin_;
    event->read_ms = 0.0;
    ++next_imu_;
    return true;
  }
  const size_t index = selected_[next_image_++];
  const ImageEntry& entry = images[index];
  event->kind = SourceEvent::Kind::kImage;
  event->t_ns = entry.t_ns;
  event->origin = image_origin_prefix_;
  event->origin += std::to_string(entry.csv_line);
  const auto t0 = std::chrono::steady_clock::now();
  // A bad image is dropped like a dropped frame (unless strict): undecodable, or not the
  // calibration's size, or not 8-bit single-channel (what the frontend takes).
  std::string problem, cause;
  try {
    event->image = dataset_.LoadImage(index, options_.camera);
  } catch (const ParseError& e) {
    if (options_.strict) throw;
    problem = e.what();
    cause = "unreadable_image";
  }
  if (problem.empty()) {
    const CameraCalibration& cam = camera();
    if (cam.width > 0 && cam.height > 0 && (event->image.cols != cam.width || event->image.rows != cam.height)) {
      problem = event->origin + ": image " + entry.path + " is " + std::to_string(event->image.cols) + "x" +
                std::to_string(event->image.rows) + ", the calibration says " + std::to_string(cam.width) + "x" +
                std::to_string(cam.height);
      cause = "image_size";
    } else if (event->image.type() != CV_8UC1) {
      problem = event->origin + ": image " + entry.path + " has " + std::to_string(event->image.channels()) +
                " channel(s) of " + (event->image.depth() == CV_8U ? "8" : "more than 8") +
                " bits; an 8-bit monochrome image was expected";
      cause = "image_type";
    }
    if (!problem.empty() && options_.strict) throw std::runtime_error(problem);
  }
  if (!problem.empty()) {
    skipped_->push_back({cause, problem});
    return Next(event);  // the next event (IMU or image), as if the frame had been dropped
  }
  event->read_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

}  // namespace dvio
