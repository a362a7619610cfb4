// Gradient statistics and contact sheets: see image_stats.h.
#include "dvio/synth/image_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace dvio::synth {

GradientStats ComputeGradientStats(const cv::Mat& gray) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw std::invalid_argument("ComputeGradientStats: need a non-empty 8-bit gray image");
  }
  GradientStats stats;
  stats.num_images = 1;
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  stats.mean_intensity = mean[0];
  stats.std_intensity = stddev[0];
  const int w = gray.cols, h = gray.rows;
  cv::Mat magnitude(h, w, CV_32F, cv::Scalar(0));
  for (int y = 1; y + 1 < h; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    const uint8_t* up = gray.ptr<uint8_t>(y - 1);
    const uint8_t* down = gray.ptr<uint8_t>(y + 1);
    float* out = magnitude.ptr<float>(y);
    for (int x = 1; x + 1 < w; ++x) {
      const float gx = 0.5f * (row[x + 1] - row[x - 1]);
      const float gy = 0.5f * (down[x] - up[x]);
      out[x] = std::sqrt(gx * gx + gy * gy);
    }
  }
  constexpr int kBlock = 32;
  long count = 0, above7 = 0, above_dso = 0;
  double sum = 0.0;
  std::vector<float> block;
  for (int by = 0; by < h; by += kBlock) {
    for (int bx = 0; bx < w; bx += kBlock) {
      block.clear();
      for (int y = std::max(1, by); y < std::min(h - 1, by + kBlock); ++y) {
        for (int x = std::max(1, bx); x < std::min(w - 1, bx + kBlock); ++x) {
          block.push_back(magnitude.at<float>(y, x));
        }
      }
      if (block.empty()) continue;
      std::vector<float> sorted = block;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const float threshold = sorted[sorted.size() / 2] + 7.0f;
      for (float g : block) {
        sum += g;
        above7 += g > 7.0f;
        above_dso += g > threshold;
        ++count;
      }
    }
  }
  stats.mean_gradient = sum / std::max(1L, count);
  stats.fraction_above_7 = static_cast<double>(above7) / std::max(1L, count);
  stats.fraction_above_dso = static_cast<double>(above_dso) / std::max(1L, count);
  return stats;
}

GradientStats ComputeGradientStats(const std::vector<std::string>& image_paths) {
  GradientStats total;
  for (const std::string& path : image_paths) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) throw std::runtime_error("cannot read image " + path);
    const GradientStats s = ComputeGradientStats(image);
    total.mean_intensity += s.mean_intensity;
    total.std_intensity += s.std_intensity;
    total.mean_gradient += s.mean_gradient;
    total.fraction_above_7 += s.fraction_above_7;
    total.fraction_above_dso += s.fraction_above_dso;
    ++total.num_images;
  }
  if (total.num_images > 0) {
    const double n = total.num_images;
    total.mean_intensity /= n;
    total.std_intensity /= n;
    total.mean_gradient /= n;
    total.fraction_above_7 /= n;
    total.fraction_above_dso /= n;
  }
  return total;
}

std::string FormatGradientStats(const std::string& label, const GradientStats& s) {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "%s: images %d, mean_intensity %.1f, std_intensity %.1f, mean_gradient %.2f, "
                "fraction_grad_above_7 %.3f, fraction_above_dso_threshold %.3f",
                label.c_str(), s.num_images, s.mean_intensity, s.std_intensity, s.mean_gradient,
                s.fraction_above_7, s.fraction_above_dso);
  return buffer;
}

cv::Mat MakeContactSheet(const std::vector<std::vector<std::pair<std::string, cv::Mat>>>& rows,
                         int tile_width) {
  int columns = 0, tile_height = 0;
  for (const auto& row : rows) {
    columns = std::max(columns, static_cast<int>(row.size()));
    for (const auto& [label, image] : row) {
      tile_height = std::max(tile_height, image.rows * tile_width / std::max(1, image.cols));
    }
  }
  cv::Mat sheet(static_cast<int>(rows.size()) * tile_height, columns * tile_width, CV_8U, cv::Scalar(0));
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const auto& [label, image] = rows[r][c];
      cv::Mat tile;
      cv::resize(image, tile, cv::Size(tile_width, image.rows * tile_width / image.cols), 0, 0, cv::INTER_AREA);
      tile.copyTo(sheet(cv::Rect(static_cast<int>(c) * tile_width, static_cast<int>(r) * tile_height, tile.cols, tile.rows)));
      const cv::Point origin(static_cast<int>(c) * tile_width + 6, static_cast<int>(r) * tile_height + 16);
      cv::putText(sheet, label, origin, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0), 3, cv::LINE_AA);
      cv::putText(sheet, label, origin, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255), 1, cv::LINE_AA);
    }
  }
  return sheet;
}

}  // namespace dvio::synth
