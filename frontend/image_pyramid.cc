// Image pyramid with central-difference gradients (DSO, TPAMI 2018, sec. III-A).
#include "dvio/frontend/image_pyramid.h"

#include <stdexcept>

namespace dvio {
namespace {

void ComputeGradients(PyramidLevel* level) {
  const int w = level->width, h = level->height;
  level->grad_sq.assign(static_cast<size_t>(w) * h, 0.0f);
  Eigen::Vector3f* d = level->data.data();
  float* g2 = level->grad_sq.data();
  // Border rows and columns: zero gradient (grad_sq already zero).
  for (int x = 0; x < w; ++x) {
    d[x][1] = d[x][2] = 0.0f;
    d[(h - 1) * w + x][1] = d[(h - 1) * w + x][2] = 0.0f;
  }
  for (int y = 1; y < h - 1; ++y) {
    Eigen::Vector3f* row = d + y * w;
    row[0][1] = row[0][2] = 0.0f;
    row[w - 1][1] = row[w - 1][2] = 0.0f;
    const Eigen::Vector3f* up = row - w;
    const Eigen::Vector3f* down = row + w;
    float* g2row = g2 + y * w;
    for (int x = 1; x < w - 1; ++x) {
      const float gx = 0.5f * (row[x + 1][0] - row[x - 1][0]);
      const float gy = 0.5f * (down[x][0] - up[x][0]);
      row[x][1] = gx;
      row[x][2] = gy;
      g2row[x] = gx * gx + gy * gy;
    }
  }
}

}  // namespace

ImagePyramid::ImagePyramid(const cv::Mat& image, int num_levels) {
  if (image.empty() || image.channels() != 1 || num_levels < 1) {
    throw std::invalid_argument("ImagePyramid: need a non-empty single-channel image and >= 1 level");
  }
  cv::Mat img = image;  // the preprocessor's CV_32F image is read in place (no copy)
  if (image.type() != CV_32FC1) image.convertTo(img, CV_32F);
  PyramidLevel l0;
  l0.width = img.cols;
  l0.height = img.rows;
  l0.data.resize(static_cast<size_t>(l0.width) * l0.height);
  for (int y = 0; y < l0.height; ++y) {
    const float* row = img.ptr<float>(y);
    for (int x = 0; x < l0.width; ++x) l0.data[y * l0.width + x] = Eigen::Vector3f(row[x], 0, 0);
  }
  ComputeGradients(&l0);
  levels_.push_back(std::move(l0));
  while (static_cast<int>(levels_.size()) < num_levels) {
    const PyramidLevel& prev = levels_.back();
    if (prev.width / 2 < 8 || prev.height / 2 < 8) break;
    PyramidLevel next;
    next.width = prev.width / 2;
    next.height = prev.height / 2;
    next.data.resize(static_cast<size_t>(next.width) * next.height);
    for (int y = 0; y < next.height; ++y) {
      for (int x = 0; x < next.width; ++x) {
        const int i = 2 * y * prev.width + 2 * x;
        const float v = 0.25f * (prev.data[i][0] + prev.data[i + 1][0] + prev.data[i + prev.width][0] +
                                 prev.data[i + prev.width + 1][0]);
        next.data[y * next.width + x] = Eigen::Vector3f(v, 0, 0);
      }
    }
    ComputeGradients(&next);
    levels_.push_back(std::move(next));
  }
}

cv::Mat ImagePyramid::IntensityImage(int l) const {
  const PyramidLevel& lv = levels_.at(l);
  cv::Mat out(lv.height, lv.width, CV_32F);
  for (int y = 0; y < lv.height; ++y) {
    for (int x = 0; x < lv.width; ++x) out.at<float>(y, x) = lv.data[y * lv.width + x][0];
  }
  return out;
}

}  // namespace dvio
