#include "dvio/vio/sensor_source.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "dvio/graph/conventions.h"

namespace dvio {

EurocOptions EurocSource::DefaultEurocOptions() {
  EurocOptions euroc;
  euroc.require_images = true;
  return euroc;
}

EurocSource::EurocSource(const std::string& path, const EurocSourceOptions& options, const EurocOptions& euroc)
    : dataset_(path, euroc), options_(options) {
  if (options_.rig) {
    rig_ = *options_.rig;
  } else if (dataset_.rig()) {
    rig_ = *dataset_.rig();
  } else {
    throw std::runtime_error(dataset_.mav0() + ": no " + options_.camera +
                             "/sensor.yaml calibration (a TUM-VI/Kalibr folder: pass --calib camchain-imucam.yaml)");
  }
  rig_.Camera(options_.camera);  // throws naming the known cameras if it is not there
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
    event->origin = dataset_.mav0() + "/imu0/data.csv";
    event->read_ms = 0.0;
    ++next_imu_;
    return true;
  }
  const size_t index = selected_[next_image_++];
  const ImageEntry& entry = images[index];
  event->kind = SourceEvent::Kind::kImage;
  event->t_ns = entry.t_ns;
  event->origin = dataset_.mav0() + "/" + options_.camera + "/data.csv:" + std::to_string(entry.csv_line);
  const auto t0 = std::chrono::steady_clock::now();
  event->image = dataset_.LoadImage(index, options_.camera);
  event->read_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

}  // namespace dvio
