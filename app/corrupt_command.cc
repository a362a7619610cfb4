// `dvio corrupt`: fault injection on an EuRoC ASL folder (issue 17), for testing what a run
// does on a user's worst day. Writes a copy of DIR/mav0 (unchanged images as symlinks to
// the originals, changed ones as new files) with the faults applied, and OUT/mav0/faults.yaml
// listing each fault and the time span it affects (so an evaluation can separate the
// affected from the unaffected parts).
//
//   dvio corrupt --dataset DIR --out OUT --fault F[,F...] [--at S] [--seed N]
//
// Faults (at --at seconds after the first image, default: the middle of the sequence):
//   drop_frames       10% of the image rows removed at random (whole sequence)
//   blackout          1 s of black images
//   noise_frames      5 images of uniform noise
//   brightness_jump   every image from --at on 1.6x brighter (saturating): an exposure jump
//   missing_images    3 listed images deleted (0, 0.5 and 1 s after --at)
//   truncated_images  3 images cut to 200 bytes
//   imu_gap_50ms      IMU rows in [at, at + 50 ms) removed
//   imu_gap_1s        IMU rows in [at, at + 1 s) removed
//   nan_imu           3 IMU rows with a NaN gyro value
//   swapped_timestamps    two consecutive image rows swapped
//   duplicated_timestamps one image row written twice
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/commands.h"
#include "dvio/io/text_parsing.h"

namespace dvio::app {
namespace {

namespace fs = std::filesystem;

struct CorruptArgs {
  std::string dataset, out, faults;
  double at_s = -1.0;  // < 0: the middle of the image span
  unsigned seed = 1;
};

const std::vector<std::string>& KnownFaults() {
  static const std::vector<std::string> faults = {
      "drop_frames",  "blackout", "noise_frames", "brightness_jump",    "missing_images",       "truncated_images",
      "imu_gap_50ms", "imu_gap_1s", "nan_imu",    "swapped_timestamps", "duplicated_timestamps"};
  return faults;
}

std::vector<std::string> ReadLines(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot read");
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

void WriteLines(const fs::path& path, const std::vector<std::string>& lines) {
  std::ofstream out(path, std::ios::trunc);
  for (const std::string& l : lines) out << l << '\n';
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

int64_t RowTime(const std::string& row) {
  const size_t comma = row.find(',');
  return std::stoll(row.substr(0, comma));
}

std::string RowFile(const std::string& row) { return std::string(Trim(row.substr(row.find(',') + 1))); }

struct Span {
  std::string fault;
  int64_t t0_ns, t1_ns;
  std::string what;
};

void RunCorrupt(const CorruptArgs& a) {
  fs::path in = fs::path(a.dataset);
  if (fs::exists(in / "mav0")) in /= "mav0";
  if (!fs::exists(in / "cam0" / "data.csv")) throw std::invalid_argument(in.string() + ": no cam0/data.csv (not an ASL folder)");
  std::vector<std::string> faults;
  {
    std::stringstream s(a.faults);
    for (std::string f; std::getline(s, f, ',');) {
      if (std::find(KnownFaults().begin(), KnownFaults().end(), f) == KnownFaults().end()) {
        std::string known;
        for (const auto& k : KnownFaults()) known += " " + k;
        throw std::invalid_argument("corrupt: unknown fault '" + f + "' (known:" + known + ")");
      }
      faults.push_back(f);
    }
  }
  if (faults.empty()) throw std::invalid_argument("corrupt: --fault names no fault");
  const fs::path out = fs::path(a.out) / "mav0";
  if (fs::exists(out)) fs::remove_all(out);
  fs::create_directories(out);
  // Copy everything but the images; link the images.
  for (const auto& entry : fs::recursive_directory_iterator(in)) {
    const fs::path rel = fs::relative(entry.path(), in);
    if (entry.is_directory()) {
      fs::create_directories(out / rel);
    } else if (rel.parent_path() == fs::path("cam0") / "data" || rel.parent_path() == fs::path("cam1") / "data") {
      fs::create_symlink(fs::absolute(entry.path()), out / rel);
    } else {
      fs::copy_file(entry.path(), out / rel);
    }
  }
  std::vector<std::string> cam = ReadLines(in / "cam0" / "data.csv");
  std::vector<size_t> rows;  // indices of data rows
  for (size_t i = 0; i < cam.size(); ++i) {
    if (!cam[i].empty() && cam[i][0] != '#') rows.push_back(i);
  }
  if (rows.size() < 10) throw std::invalid_argument("corrupt: fewer than 10 images");
  const int64_t first = RowTime(cam[rows.front()]), last = RowTime(cam[rows.back()]);
  const int64_t at = a.at_s >= 0 ? first + static_cast<int64_t>(a.at_s * 1e9) : first + (last - first) / 2;
  auto row_at = [&](int64_t t) {  // first data row at or after t
    for (size_t k = 0; k < rows.size(); ++k) {
      if (RowTime(cam[rows[k]]) >= t) return k;
    }
    return rows.size() - 1;
  };
  const fs::path data = out / "cam0" / "data";
  auto image_path = [&](size_t k) { return data / RowFile(cam[rows[k]]); };
  auto replace_image = [&](size_t k, const std::function<cv::Mat(const cv::Mat&)>& f) {
    const fs::path p = image_path(k);
    const cv::Mat original = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    if (original.empty()) throw std::runtime_error(p.string() + ": cannot decode");
    fs::remove(p);
    if (!cv::imwrite(p.string(), f(original))) throw std::runtime_error(p.string() + ": cannot write");
  };
  std::mt19937 rng(a.seed);
  std::vector<Span> spans;
  std::set<size_t> drop_rows;
  std::vector<std::pair<size_t, size_t>> swaps;
  std::vector<size_t> duplicates;
  std::vector<std::string> imu;
  const fs::path imu_path = out / "imu0" / "data.csv";
  const bool has_imu = fs::exists(imu_path);
  if (has_imu) imu = ReadLines(imu_path);
  std::set<size_t> imu_drop, imu_nan;
  for (const std::string& f : faults) {
    const size_t k0 = row_at(at);
    if (f == "drop_frames") {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (size_t k = 1; k < rows.size(); ++k) {
        if (u(rng) < 0.1) drop_rows.insert(rows[k]);
      }
      spans.push_back({f, first, last, std::to_string(drop_rows.size()) + " image rows removed at random"});
    } else if (f == "blackout" || f == "noise_frames") {
      const size_t k1 = f == "blackout" ? row_at(at + 1'000'000'000LL) : std::min(rows.size(), k0 + 5);
      for (size_t k = k0; k < k1; ++k) {
        replace_image(k, [&](const cv::Mat& m) {
          cv::Mat r(m.size(), m.type(), cv::Scalar::all(0));
          if (f == "noise_frames") cv::randu(r, cv::Scalar::all(0), cv::Scalar::all(m.depth() == CV_16U ? 65535 : 255));
          return r;
        });
      }
      spans.push_back({f, RowTime(cam[rows[k0]]), RowTime(cam[rows[k1 - 1]]), std::to_string(k1 - k0) + " images"});
    } else if (f == "brightness_jump") {
      for (size_t k = k0; k < rows.size(); ++k) {
        replace_image(k, [](const cv::Mat& m) {
          cv::Mat r;
          m.convertTo(r, m.type(), 1.6);
          return r;
        });
      }
      spans.push_back({f, RowTime(cam[rows[k0]]), last, "images x1.6 (saturating) from here on"});
    } else if (f == "missing_images" || f == "truncated_images") {
      for (int j = 0; j < 3; ++j) {
        const size_t k = row_at(at + j * 500'000'000LL);
        const fs::path p = image_path(k);
        if (f == "missing_images") {
          fs::remove(p);
        } else {
          const fs::path original = fs::read_symlink(p);
          fs::remove(p);
          fs::copy_file(original, p);
          fs::resize_file(p, 200);
        }
        spans.push_back({f, RowTime(cam[rows[k]]), RowTime(cam[rows[k]]), p.filename().string()});
      }
    } else if (f == "imu_gap_50ms" || f == "imu_gap_1s" || f == "nan_imu") {
      if (!has_imu) throw std::invalid_argument("corrupt: " + f + " needs imu0/data.csv");
      const int64_t gap = f == "imu_gap_50ms" ? 50'000'000LL : 1'000'000'000LL;
      int nan_left = 3;
      int64_t t_first = -1, t_last = -1;
      for (size_t i = 0; i < imu.size(); ++i) {
        if (imu[i].empty() || imu[i][0] == '#') continue;
        const int64_t t = RowTime(imu[i]);
        if (f == "nan_imu") {
          if (t >= at && nan_left > 0 && (nan_left == 3 || t >= t_last + 100'000'000LL)) {
            imu_nan.insert(i);
            if (t_first < 0) t_first = t;
            t_last = t;
            --nan_left;
          }
        } else if (t >= at && t < at + gap) {
          imu_drop.insert(i);
          if (t_first < 0) t_first = t;
          t_last = t;
        }
      }
      spans.push_back({f, t_first, t_last,
                       std::to_string(f == "nan_imu" ? imu_nan.size() : imu_drop.size()) + " IMU rows"});
    } else if (f == "swapped_timestamps") {
      swaps.emplace_back(rows[k0], rows[std::min(rows.size() - 1, k0 + 1)]);
      spans.push_back({f, RowTime(cam[rows[k0]]), RowTime(cam[rows[std::min(rows.size() - 1, k0 + 1)]]), "2 image rows"});
    } else if (f == "duplicated_timestamps") {
      duplicates.push_back(rows[k0]);
      spans.push_back({f, RowTime(cam[rows[k0]]), RowTime(cam[rows[k0]]), "1 image row twice"});
    }
  }
  std::vector<std::string> cam_out;
  std::vector<std::string> swapped = cam;
  for (const auto& [i, j] : swaps) std::swap(swapped[i], swapped[j]);
  for (size_t i = 0; i < swapped.size(); ++i) {
    if (drop_rows.count(i)) continue;
    cam_out.push_back(swapped[i]);
    if (std::find(duplicates.begin(), duplicates.end(), i) != duplicates.end()) cam_out.push_back(swapped[i]);
  }
  WriteLines(out / "cam0" / "data.csv", cam_out);
  if (has_imu && (!imu_drop.empty() || !imu_nan.empty())) {
    std::vector<std::string> imu_out;
    for (size_t i = 0; i < imu.size(); ++i) {
      if (imu_drop.count(i)) continue;
      if (imu_nan.count(i)) {
        const size_t c = imu[i].find(',');
        const size_t c2 = imu[i].find(',', c + 1);
        imu_out.push_back(imu[i].substr(0, c + 1) + "nan" + imu[i].substr(c2));
      } else {
        imu_out.push_back(imu[i]);
      }
    }
    WriteLines(imu_path, imu_out);
  }
  std::ofstream yaml(out / "faults.yaml");
  yaml << "# dvio corrupt --dataset " << in.string() << " --fault " << a.faults << " --seed " << a.seed << "\n";
  yaml << "source: \"" << in.string() << "\"\nfaults:\n";
  for (const Span& s : spans) {
    yaml << "  - {fault: " << s.fault << ", t0_ns: " << s.t0_ns << ", t1_ns: " << s.t1_ns << ", what: \"" << s.what
         << "\"}\n";
    std::printf("fault: %s [%lld, %lld] ns: %s\n", s.fault.c_str(), static_cast<long long>(s.t0_ns),
                static_cast<long long>(s.t1_ns), s.what.c_str());
  }
  std::printf("wrote: %s\n", out.string().c_str());
}

}  // namespace

void RegisterCorruptCommand(CLI::App& app) {
  auto args = std::make_shared<CorruptArgs>();
  std::string known;
  for (const auto& k : KnownFaults()) known += (known.empty() ? "" : ", ") + k;
  CLI::App* cmd = app.add_subcommand(
      "corrupt", "Fault injection: copy an ASL folder with faults applied (OUT/mav0, faults.yaml lists them)");
  cmd->add_option("--dataset", args->dataset, "ASL sequence folder or its mav0")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", args->out, "output folder (OUT/mav0 is replaced)")->required();
  cmd->add_option("--fault", args->faults, "comma-separated faults: " + known)->required();
  cmd->add_option("--at", args->at_s, "where the faults start, seconds after the first image (default: the middle)");
  cmd->add_option("--seed", args->seed, "random seed (drop_frames, noise_frames)")->capture_default_str();
  cmd->callback([args]() { RunCorrupt(*args); });
}

}  // namespace dvio::app
