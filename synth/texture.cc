// Mipmapped textures: see texture.h.
#include "dvio/synth/texture.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dvio/synth/random.h"

namespace dvio::synth {
namespace {

inline int Mirror(int i, int n) {
  if (static_cast<unsigned>(i) < static_cast<unsigned>(n)) return i;  // common case
  const int period = 2 * n;
  int m = i % period;
  if (m < 0) m += period;
  return m < n ? m : period - 1 - m;
}

}  // namespace

MipmapTexture::MipmapTexture(const cv::Mat& image, std::string name) : name_(std::move(name)) {
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    gray = image;
  }
  cv::Mat level0;
  gray.convertTo(level0, CV_32F, gray.depth() == CV_8U ? 1.0 / 255.0 : 1.0);
  levels_.push_back(level0);
  // Box-filtered halving (INTER_AREA) down to a few texels.
  while (levels_.back().cols > 2 && levels_.back().rows > 2) {
    const cv::Mat& prev = levels_.back();
    cv::Mat next;
    cv::resize(prev, next, cv::Size((prev.cols + 1) / 2, (prev.rows + 1) / 2), 0, 0,
               cv::INTER_AREA);
    levels_.push_back(next);
  }
}

float MipmapTexture::Bilinear(int level, double u, double v) const {
  const cv::Mat& img = levels_[level];
  // Level-l texel coordinates of a level-0 position (texel centres at integers).
  const double scale = 1.0 / static_cast<double>(1 << level);
  const double ul = (u + 0.5) * scale - 0.5;
  const double vl = (v + 0.5) * scale - 0.5;
  const double fu = std::floor(ul), fv = std::floor(vl);
  const float au = static_cast<float>(ul - fu), av = static_cast<float>(vl - fv);
  const int iu = static_cast<int>(fu), iv = static_cast<int>(fv);
  const int u0 = Mirror(iu, img.cols), u1 = Mirror(iu + 1, img.cols);
  const int v0 = Mirror(iv, img.rows), v1 = Mirror(iv + 1, img.rows);
  const float* r0 = img.ptr<float>(v0);
  const float* r1 = img.ptr<float>(v1);
  const float top = r0[u0] + au * (r0[u1] - r0[u0]);
  const float bottom = r1[u0] + au * (r1[u1] - r1[u0]);
  return top + av * (bottom - top);
}

float MipmapTexture::SampleLod(double u, double v, double lod) const {
  const double max_lod = num_levels() - 1;
  lod = std::clamp(lod, 0.0, max_lod);
  const int l0 = static_cast<int>(lod);
  const float frac = static_cast<float>(lod - l0);
  const float a = Bilinear(l0, u, v);
  if (frac <= 0.0f || l0 + 1 > max_lod) return a;
  return a + frac * (Bilinear(l0 + 1, u, v) - a);
}

float MipmapTexture::Sample(double u, double v, const Eigen::Vector2d& d_uv_d_x,
                            const Eigen::Vector2d& d_uv_d_y, int max_taps) const {
  const double lx = d_uv_d_x.norm(), ly = d_uv_d_y.norm();
  const Eigen::Vector2d& major = lx >= ly ? d_uv_d_x : d_uv_d_y;
  const double l_major = std::max(lx, ly);
  const double l_minor = std::min(lx, ly);
  const int taps = std::clamp(static_cast<int>(std::ceil(l_major / std::max(l_minor, 1e-9))), 1,
                              std::max(1, max_taps));
  const double footprint = std::max(l_minor, l_major / taps);
  const double lod = footprint > 1.0 ? std::log2(footprint) : 0.0;
  if (taps == 1) return SampleLod(u, v, lod);
  float sum = 0.0f;
  for (int k = 0; k < taps; ++k) {
    const double offset = (k + 0.5) / taps - 0.5;
    sum += SampleLod(u + offset * major.x(), v + offset * major.y(), lod);
  }
  return sum / static_cast<float>(taps);
}

cv::Mat ProceduralTexture(int size, uint64_t seed) {
  cv::Mat acc(size, size, CV_32F, cv::Scalar(0.5));
  // Value noise: octaves of random grids, bicubically upsampled.
  double amplitude = 0.22;
  for (int cells = 4; cells <= size / 4; cells *= 2, amplitude *= 0.6) {
    cv::Mat grid(cells, cells, CV_32F);
    for (int r = 0; r < cells; ++r) {
      for (int c = 0; c < cells; ++c) {
        grid.at<float>(r, c) =
            static_cast<float>(amplitude * (2.0 * Uniform(seed, cells, r * cells + c) - 1.0));
      }
    }
    cv::Mat up;
    cv::resize(grid, up, acc.size(), 0, 0, cv::INTER_CUBIC);
    acc += up;
  }
  // Shapes with sharp edges: rectangles, discs, strokes.
  for (int k = 0; k < 60; ++k) {
    const double shade = Uniform(seed, 7001, k);
    const int x = static_cast<int>(Uniform(seed, 7002, k) * size);
    const int y = static_cast<int>(Uniform(seed, 7003, k) * size);
    const int w = 4 + static_cast<int>(Uniform(seed, 7004, k) * size / 6);
    const int h = 4 + static_cast<int>(Uniform(seed, 7005, k) * size / 6);
    const cv::Scalar colour(shade);
    switch (k % 3) {
      case 0: cv::rectangle(acc, cv::Rect(x, y, w, h), colour, cv::FILLED, cv::LINE_AA); break;
      case 1: cv::circle(acc, cv::Point(x, y), w / 2, colour, cv::FILLED, cv::LINE_AA); break;
      default: cv::line(acc, cv::Point(x, y), cv::Point(x + w, y + h), colour, 1 + w / 12, cv::LINE_AA);
    }
  }
  cv::Mat out;
  acc.convertTo(out, CV_8U, 255.0);
  return out;
}

std::shared_ptr<const MipmapTexture> LoadTextureOrProcedural(const std::string& directory,
                                                             const std::string& file,
                                                             uint64_t fallback_seed) {
  const std::string path = directory + "/" + file;
  if (!directory.empty() && std::filesystem::exists(path)) {
    cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (!image.empty()) return std::make_shared<MipmapTexture>(image, file);
  }
  return std::make_shared<MipmapTexture>(ProceduralTexture(512, fallback_seed),
                                         "procedural:" + std::to_string(fallback_seed));
}

}  // namespace dvio::synth
