// EuRoC ASL folder reader; layout and bad-input policy in euroc_dataset.h.
#include "dvio/io/euroc_dataset.h"

#include <opencv2/imgcodecs.hpp>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "dvio/io/png_decoder.h"

namespace fs = std::filesystem;

namespace dvio {
namespace {

void Merge(ReadReport* into, const ReadReport& from) {
  into->rows_read += from.rows_read;
  into->rows_skipped += from.rows_skipped;
  into->warnings.insert(into->warnings.end(), from.warnings.begin(), from.warnings.end());
}

}  // namespace

std::vector<ImageEntry> ReadImageList(std::istream& in, const std::string& name, const std::string& image_dir,
                                      const EurocOptions& options, ReadReport* report, bool check_files) {
  const WarningSink& warn = options.warn;
  std::vector<ImageEntry> list;
  TableReader reader(in, name, Delimiter::kComma);
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (f.size() != 2 || f[1].empty()) {
      HandleBadRow(reader, options.image_rows,
                   "expected 2 columns (timestamp [ns], filename), got " + std::to_string(f.size()), warn, report);
      continue;
    }
    ImageEntry image;
    image.csv_line = reader.line_number();
    std::string why, warning;
    if (!ParseTimestampNs(f[0], options.timestamps, &image.t_ns, &why, &warning)) {
      HandleBadRow(reader, options.image_rows, why, warn, report);
      continue;
    }
    if (!warning.empty()) EmitWarning(warn, reader.Where(warning));
    if (!list.empty() && image.t_ns <= list.back().t_ns) {
      HandleBadRow(reader, options.non_monotonic,
                   std::string(image.t_ns == list.back().t_ns ? "duplicate" : "decreasing") + " image timestamp " +
                       std::to_string(image.t_ns) + " (previous " + std::to_string(list.back().t_ns) + ")",
                   warn, report);
      continue;
    }
    // An absolute filename would silently read an image from outside the camera folder
    // (path / "/x" is "/x"); found by tests/fuzz/image_list_fuzz ("7,/////////").
    if (fs::path(std::string(f[1])).is_absolute()) {
      HandleBadRow(reader, options.image_rows,
                   "filename '" + std::string(f[1]) + "' is an absolute path (expected a file in " + image_dir + ")",
                   warn, report);
      continue;
    }
    image.path = (fs::path(image_dir) / std::string(f[1])).string();
    std::error_code ec;
    if (check_files && !fs::is_regular_file(image.path, ec)) {
      HandleBadRow(reader, options.missing_image, "listed image " + image.path + " does not exist", warn, report);
      continue;
    }
    list.push_back(image);
    if (report != nullptr) ++report->rows_read;
  }
  return list;
}

EurocDataset::EurocDataset(const std::string& path, const EurocOptions& options) : options_(options) {
  fs::path mav0 = path;
  if (fs::is_directory(mav0 / "mav0")) mav0 /= "mav0";
  if (!fs::is_directory(mav0)) {
    throw ParseError(path, 0, fs::exists(path) ? "is not a folder" : "no such folder (expected an EuRoC sequence)");
  }
  if (mav0.filename() != "mav0" && !fs::exists(mav0 / "imu0") && !fs::exists(mav0 / "cam0")) {
    throw ParseError(path, 0, "not an EuRoC ASL folder: no mav0/, imu0/ or cam0/ inside");
  }
  mav0_ = mav0.string();
  WarningSink warn = options.warn;

  const fs::path imu_csv = mav0 / "imu0" / "data.csv";
  if (fs::exists(imu_csv)) {
    ImuReadOptions imu_options = options.imu;
    if (!imu_options.warn) imu_options.warn = warn;
    ReadReport r;
    imu_ = ReadImuCsv(imu_csv.string(), imu_options, &r);
    Merge(&report_, r);
  } else if (options.require_imu) {
    throw ParseError(imu_csv.string(), 0, "missing (this run needs the IMU)");
  }

  for (const auto& entry : fs::directory_iterator(mav0)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.rfind("cam", 0) != 0) continue;
    const fs::path csv = entry.path() / "data.csv";
    if (!fs::exists(csv)) throw ParseError(csv.string(), 0, "missing: camera folder " + name + " has no data.csv");
    image_csv_[name] = csv.string();
    if (fs::is_directory(csv)) throw ParseError(csv.string(), 0, "is a directory, expected a text file");
    std::ifstream in(csv, std::ios::binary);
    if (!in) throw ParseError(csv.string(), 0, std::string("cannot open file: ") + std::strerror(errno));
    images_[name] = ReadImageList(in, csv.string(), (entry.path() / "data").string(), options, &report_);
  }
  if (images_.empty() && options.require_images) {
    throw ParseError(mav0_, 0, "no camera folder (mav0/cam0/data.csv) and this run needs images");
  }
  if (images_.empty() && imu_.empty()) throw ParseError(mav0_, 0, "neither imu0/data.csv nor cam0/data.csv");

  for (const char* folder : {"state_groundtruth_estimate0", "gt0", "mocap0"}) {
    const fs::path gt = mav0 / folder / "data.csv";
    if (!fs::exists(gt)) continue;
    TrajectoryReadOptions gt_options = options.ground_truth;
    if (!gt_options.warn) gt_options.warn = warn;
    ReadReport r;
    ground_truth_ = ReadTrajectory(gt.string(), gt_options, &r);
    Merge(&report_, r);
    break;
  }
  bool any_camera_yaml = false;
  for (const auto& [name, csv] : image_csv_) any_camera_yaml |= fs::exists(mav0 / name / "sensor.yaml");
  if (any_camera_yaml) rig_ = LoadRigFromEuroc(mav0_);
  if (fs::exists(mav0 / "body.yaml")) LoadYamlFile((mav0 / "body.yaml").string());  // validates it
}

std::vector<std::string> EurocDataset::CameraNames() const {
  std::vector<std::string> names;
  for (const auto& [name, list] : images_) names.push_back(name);
  return names;
}

const std::vector<ImageEntry>& EurocDataset::Images(const std::string& camera) const {
  static const std::vector<ImageEntry> kNone;
  const auto it = images_.find(camera);
  return it == images_.end() ? kNone : it->second;
}

cv::Mat EurocDataset::LoadImage(size_t index, const std::string& camera) const {
  const std::vector<ImageEntry>& list = Images(camera);
  if (index >= list.size()) {
    throw std::out_of_range("image index " + std::to_string(index) + " out of range for " + camera + " (" +
                            std::to_string(list.size()) + " images)");
  }
  const ImageEntry& image = list[index];
  cv::Mat pixels;
  try {
    pixels = ReadImageUnchanged(image.path);  // imread's result, 8-bit grey PNG decoded faster
  } catch (const cv::Exception&) {
    pixels.release();  // reported below like any undecodable file
  }
  if (pixels.empty()) {
    throw ParseError(image_csv_.at(camera), image.csv_line,
                     "image " + image.path + " (t_ns " + std::to_string(image.t_ns) + ") cannot be decoded");
  }
  return pixels;
}

EurocEventStream::EurocEventStream(const EurocDataset& dataset, const std::string& camera, bool decode_images)
    : dataset_(dataset), camera_(camera), decode_(decode_images), images_(dataset.Images(camera)) {}

bool EurocEventStream::Next(SensorEvent* event) {
  const auto& imu = dataset_.imu();
  while (true) {
    const bool has_imu = next_imu_ < imu.size();
    const bool has_image = next_image_ < images_.size();
    if (!has_imu && !has_image) return false;
    if (has_imu && (!has_image || imu[next_imu_].t_ns <= images_[next_image_].t_ns)) {
      *event = SensorEvent();
      event->kind = SensorEvent::Kind::kImu;
      event->index = next_imu_;
      event->imu = &imu[next_imu_];
      event->t_ns = imu[next_imu_].t_ns;
      ++next_imu_;
      return true;
    }
    const size_t index = next_image_++;
    *event = SensorEvent();
    event->kind = SensorEvent::Kind::kImage;
    event->index = index;
    event->image = &images_[index];
    event->t_ns = images_[index].t_ns;
    if (!decode_) return true;
    try {
      event->pixels = dataset_.LoadImage(index, camera_);
      return true;
    } catch (const ParseError& e) {
      if (dataset_.options().unreadable_image == RowPolicy::kError) throw;
      ++skipped_images_;
      EmitWarning(dataset_.options().warn, std::string("skipped image: ") + e.what());
    }
  }
}

}  // namespace dvio
