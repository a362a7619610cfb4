// Image pyramid with central-difference gradients (DSO, TPAMI 2018, sec. III-A).
#include "dvio/frontend/image_pyramid.h"

#include <stdexcept>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dvio {
namespace {

// One level from planar intensities (rows `stride` floats apart): (I, dI/dx, dI/dy)
// interleaved and |grad I|^2 in one pass. Central differences 0.5 (right - left), zero on
// the one-pixel border.
void FillLevel(const float* intensity, size_t stride, int w, int h, PyramidLevel* level) {
  level->width = w;
  level->height = h;
  level->data.resize(static_cast<size_t>(w) * h);
  level->grad_sq.resize(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    const float* row = intensity + y * stride;
    Eigen::Vector3f* d = level->data.data() + static_cast<size_t>(y) * w;
    float* g2 = level->grad_sq.data() + static_cast<size_t>(y) * w;
    if (y == 0 || y == h - 1 || w < 3) {
      for (int x = 0; x < w; ++x) {
        d[x] = Eigen::Vector3f(row[x], 0.0f, 0.0f);
        g2[x] = 0.0f;
      }
      continue;
    }
    const float* up = row - stride;
    const float* down = row + stride;
    d[0] = Eigen::Vector3f(row[0], 0.0f, 0.0f);
    g2[0] = 0.0f;
    int x = 1;
#if defined(__SSE2__)
    // Four pixels at a time: the same float operations in lanes, then (I, gx, gy) x 4
    // interleaved by shuffles into three stores.
    const __m128 half = _mm_set1_ps(0.5f);
    for (; x + 4 <= w - 1; x += 4) {
      const __m128 I = _mm_loadu_ps(row + x);
      const __m128 gx = _mm_mul_ps(half, _mm_sub_ps(_mm_loadu_ps(row + x + 1), _mm_loadu_ps(row + x - 1)));
      const __m128 gy = _mm_mul_ps(half, _mm_sub_ps(_mm_loadu_ps(down + x), _mm_loadu_ps(up + x)));
      _mm_storeu_ps(g2 + x, _mm_add_ps(_mm_mul_ps(gx, gx), _mm_mul_ps(gy, gy)));
      const __m128 lo = _mm_unpacklo_ps(I, gx);  // I0 x0 I1 x1
      const __m128 hi = _mm_unpackhi_ps(I, gx);  // I2 x2 I3 x3
      const __m128 t0 = _mm_shuffle_ps(gy, lo, _MM_SHUFFLE(2, 2, 0, 0));  // y0 y0 I1 I1
      const __m128 t1 = _mm_shuffle_ps(lo, gy, _MM_SHUFFLE(1, 1, 3, 3));  // x1 x1 y1 y1
      const __m128 t2 = _mm_shuffle_ps(gy, hi, _MM_SHUFFLE(2, 2, 2, 2));  // y2 y2 I3 I3
      const __m128 t3 = _mm_shuffle_ps(hi, gy, _MM_SHUFFLE(3, 3, 3, 3));  // x3 x3 y3 y3
      float* out = d[x].data();
      _mm_storeu_ps(out, _mm_shuffle_ps(lo, t0, _MM_SHUFFLE(2, 0, 1, 0)));      // I0 x0 y0 I1
      _mm_storeu_ps(out + 4, _mm_shuffle_ps(t1, hi, _MM_SHUFFLE(1, 0, 2, 0)));  // x1 y1 I2 x2
      _mm_storeu_ps(out + 8, _mm_shuffle_ps(t2, t3, _MM_SHUFFLE(2, 0, 2, 0)));  // y2 I3 x3 y3
    }
#endif
    for (; x < w - 1; ++x) {
      const float gx = 0.5f * (row[x + 1] - row[x - 1]);
      const float gy = 0.5f * (down[x] - up[x]);
      float* p = d[x].data();
      p[0] = row[x];
      p[1] = gx;
      p[2] = gy;
      g2[x] = gx * gx + gy * gy;
    }
    d[w - 1] = Eigen::Vector3f(row[w - 1], 0.0f, 0.0f);
    g2[w - 1] = 0.0f;
  }
}

}  // namespace

ImagePyramid::ImagePyramid(const cv::Mat& image, int num_levels) {
  BuildScratch scratch;
  Build(image, num_levels, &scratch);
}

void ImagePyramid::Build(const cv::Mat& image, int num_levels, BuildScratch* scratch) {
  if (image.empty() || image.channels() != 1 || num_levels < 1) {
    throw std::invalid_argument("ImagePyramid: need a non-empty single-channel image and >= 1 level");
  }
  const cv::Mat* src = &image;  // the preprocessor's CV_32F image is read in place (no copy)
  if (image.type() != CV_32FC1 || !image.isContinuous()) {
    image.convertTo(scratch->converted, CV_32F);  // reuses the buffer at the same size
    if (!scratch->converted.isContinuous()) scratch->converted = scratch->converted.clone();
    src = &scratch->converted;
  }
  const cv::Mat& img = *src;
  // Levels: halve while both sides stay >= 8 pixels.
  int count = 1;
  for (int w = img.cols, h = img.rows; count < num_levels && w / 2 >= 8 && h / 2 >= 8; w /= 2, h /= 2) ++count;
  levels_.resize(static_cast<size_t>(count));
  FillLevel(img.ptr<float>(0), static_cast<size_t>(img.cols), img.cols, img.rows, &levels_[0]);
  // The current level's intensities, planar (level 0: the image itself).
  std::vector<float>& planar = scratch->planar;
  std::vector<float>& next_planar = scratch->next_planar;
  const float* prev_i = img.ptr<float>(0);
  for (int l = 1; l < count; ++l) {
    const int pw = levels_[l - 1].width;
    const int nw = pw / 2, nh = levels_[l - 1].height / 2;
    next_planar.resize(static_cast<size_t>(nw) * nh);
    for (int y = 0; y < nh; ++y) {
      const float* r0 = prev_i + static_cast<size_t>(2 * y) * pw;
      const float* r1 = r0 + pw;
      float* out = next_planar.data() + static_cast<size_t>(y) * nw;
      for (int x = 0; x < nw; ++x) out[x] = 0.25f * (r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1]);
    }
    FillLevel(next_planar.data(), static_cast<size_t>(nw), nw, nh, &levels_[l]);
    planar.swap(next_planar);
    prev_i = planar.data();
  }
}

cv::Mat ImagePyramid::IntensityImage(int l) const {
  cv::Mat out;
  IntensityImageTo(l, &out);
  return out;
}

void ImagePyramid::IntensityImageTo(int l, cv::Mat* out) const {
  const PyramidLevel& lv = levels_.at(l);
  out->create(lv.height, lv.width, CV_32F);
  for (int y = 0; y < lv.height; ++y) {
    float* row = out->ptr<float>(y);
    for (int x = 0; x < lv.width; ++x) row[x] = lv.data[y * lv.width + x][0];
  }
}

}  // namespace dvio
