// DSO candidate point selection (TPAMI 2018, sec. IV-D; see pixel_selector.h).
#include "dvio/frontend/pixel_selector.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "dvio/frontend/cpu_features.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define DVIO_SELECTOR_AVX2 1
#else
#define DVIO_SELECTOR_AVX2 0
#endif

namespace dvio {
namespace {

#if DVIO_SELECTOR_AVX2
// The columns lx0 <= lx < lx1 with !(g2[lx] <= t2[lx]) (the scalar loop's test: a NaN
// passes), in increasing lx, into out; returns their number.
__attribute__((target("avx2"))) int PassingColumnsAvx2(const float* g2, const float* t2, int lx0, int lx1,
                                                       int* out) {
  int n = 0, lx = lx0;
  for (; lx + 8 <= lx1; lx += 8) {
    const __m256 pass = _mm256_cmp_ps(_mm256_loadu_ps(g2 + lx), _mm256_loadu_ps(t2 + lx), _CMP_NLE_UQ);
    unsigned bits = static_cast<unsigned>(_mm256_movemask_ps(pass));
    while (bits != 0) {
      out[n++] = lx + __builtin_ctz(bits);
      bits &= bits - 1;
    }
  }
  for (; lx < lx1; ++lx) {
    if (!(g2[lx] <= t2[lx])) out[n++] = lx;
  }
  return n;
}

// bins[x] = the histogram bin of g2[x] for x0 <= x < x1: min(sqrt(g2), 49) truncated, a NaN
// (sqrt of a negative or NaN) 49 (minps returns its second operand then).
__attribute__((target("avx2"))) void HistogramBinsAvx2(const float* g2, int x0, int x1, int* bins) {
  const __m256 cap = _mm256_set1_ps(49.0f);
  int x = x0;
  for (; x + 8 <= x1; x += 8) {
    const __m256 s = _mm256_min_ps(_mm256_sqrt_ps(_mm256_loadu_ps(g2 + x)), cap);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(bins + x), _mm256_cvttps_epi32(s));
  }
  for (; x < x1; ++x) {
    const float s = std::sqrt(g2[x]);
    bins[x] = s < 49.0f ? static_cast<int>(s) : 49;
  }
}
#endif

void HistogramBinsScalar(const float* g2, int x0, int x1, int* bins) {
  for (int x = x0; x < x1; ++x) {
    const float s = std::sqrt(g2[x]);
    bins[x] = s < 49.0f ? static_cast<int>(s) : 49;
  }
}

// The original quantile search over one block's histogram.
int HistogramQuantile(const int* hist, int count, double quantile) {
  const int wanted = static_cast<int>(count * quantile + 0.5);
  int acc = 0;
  for (int i = 0; i < 50; ++i) {
    acc += hist[i];
    if (acc > wanted) return i;
  }
  return 49;
}

}  // namespace

void PixelSelector::BlockQuantilesByRows(const PyramidLevel& l0) const {
  // The blocks' pixel ranges of the original loop: block bx covers [max(1, bx b), x1) with
  // x1 = (bx + 1) b, the last one to width - 1; together [1, width - 1), and the same for rows.
  const int b = options_.histogram_block, w = l0.width, h = l0.height;
  constexpr int kBins = 64, kTables = 4;
  auto x_range = [&](int bx, int* x0, int* x1) {
    *x0 = std::max(1, bx * b);
    *x1 = (bx == blocks_x_ - 1) ? w - 1 : (bx + 1) * b;
  };
  row_bins_.resize(static_cast<size_t>(std::max(w, 1)));
  block_hist_.resize(static_cast<size_t>(kTables) * blocks_x_ * kBins);
  int* bins = row_bins_.data();
#if DVIO_SELECTOR_AVX2
  const bool avx2 = CpuHasAvx2();
#endif
  for (int by = 0; by < blocks_y_; ++by) {
    std::fill(block_hist_.begin(), block_hist_.end(), 0);
    const int y0 = std::max(1, by * b), y1 = (by == blocks_y_ - 1) ? h - 1 : (by + 1) * b;
    for (int y = y0; y < y1; ++y) {
      const float* g2 = &l0.grad_sq[static_cast<size_t>(y) * w];
#if DVIO_SELECTOR_AVX2
      if (avx2) {
        HistogramBinsAvx2(g2, 1, w - 1, bins);
      } else {
        HistogramBinsScalar(g2, 1, w - 1, bins);
      }
#else
      HistogramBinsScalar(g2, 1, w - 1, bins);
#endif
      for (int bx = 0; bx < blocks_x_; ++bx) {
        int x0 = 0, x1 = 0;
        x_range(bx, &x0, &x1);
        int* t0 = &block_hist_[static_cast<size_t>(bx) * kBins];
        int* t1 = t0 + static_cast<size_t>(blocks_x_) * kBins;
        int* t2 = t1 + static_cast<size_t>(blocks_x_) * kBins;
        int* t3 = t2 + static_cast<size_t>(blocks_x_) * kBins;
        int x = x0;
        for (; x + 4 <= x1; x += 4) {
          ++t0[bins[x]];
          ++t1[bins[x + 1]];
          ++t2[bins[x + 2]];
          ++t3[bins[x + 3]];
        }
        for (; x < x1; ++x) ++t0[bins[x]];
      }
    }
    for (int bx = 0; bx < blocks_x_; ++bx) {
      int x0 = 0, x1 = 0;
      x_range(bx, &x0, &x1);
      const int count = std::max(0, x1 - x0) * std::max(0, y1 - y0);
      int hist[50];
      const size_t stride = static_cast<size_t>(blocks_x_) * kBins;
      const int* t = &block_hist_[static_cast<size_t>(bx) * kBins];
      for (int i = 0; i < 50; ++i) hist[i] = t[i] + t[stride + i] + t[2 * stride + i] + t[3 * stride + i];
      const int q = HistogramQuantile(hist, count, options_.gradient_quantile);
      raw_thresholds_[static_cast<size_t>(by) * blocks_x_ + bx] = static_cast<float>(q + options_.gradient_offset);
    }
  }
}

void PixelSelector::ComputeThresholds(const PyramidLevel& l0) const {
  const int b = options_.histogram_block;
  blocks_x_ = std::max(1, l0.width / b);
  blocks_y_ = std::max(1, l0.height / b);
  raw_thresholds_.assign(static_cast<size_t>(blocks_x_) * blocks_y_, 0.f);
  std::vector<float>& raw = raw_thresholds_;
  if (options_.fast_thresholds) BlockQuantilesByRows(l0);
  std::vector<int> hist(options_.fast_thresholds ? 0 : 50);
  for (int by = 0; by < blocks_y_ && !options_.fast_thresholds; ++by) {
    for (int bx = 0; bx < blocks_x_; ++bx) {
      std::fill(hist.begin(), hist.end(), 0);
      int count = 0;
      const int x1 = (bx == blocks_x_ - 1) ? l0.width - 1 : (bx + 1) * b;
      const int y1 = (by == blocks_y_ - 1) ? l0.height - 1 : (by + 1) * b;
      for (int y = std::max(1, by * b); y < y1; ++y) {
        for (int x = std::max(1, bx * b); x < x1; ++x) {
          const int g = std::min(49, static_cast<int>(std::sqrt(l0.grad_sq[y * l0.width + x])));
          ++hist[g];
          ++count;
        }
      }
      const int wanted = static_cast<int>(count * options_.gradient_quantile + 0.5);
      int acc = 0, q = 49;
      for (int i = 0; i < 50; ++i) {
        acc += hist[i];
        if (acc > wanted) {
          q = i;
          break;
        }
      }
      raw[by * blocks_x_ + bx] = static_cast<float>(q + options_.gradient_offset);
    }
  }
  thresholds_.assign(raw.size(), 0.f);
  for (int by = 0; by < blocks_y_; ++by) {
    for (int bx = 0; bx < blocks_x_; ++bx) {
      float sum = 0.f;
      int n = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = bx + dx, y = by + dy;
          if (x < 0 || y < 0 || x >= blocks_x_ || y >= blocks_y_) continue;
          sum += raw[y * blocks_x_ + x];
          ++n;
        }
      }
      thresholds_[by * blocks_x_ + bx] = sum / n;
    }
  }
}

void PixelSelector::BuildCandidateLists(const ImagePyramid& pyramid) const {
  const PyramidLevel& l0 = pyramid.level(0);
  const int w = l0.width, h = l0.height, border = options_.border;
  const float factors[3] = {1.f, static_cast<float>(options_.coarse_factor),
                            static_cast<float>(options_.coarse_factor * options_.coarse_factor)};
#if DVIO_SELECTOR_AVX2
  const bool avx2 = options_.avx2_lists && CpuHasAvx2();
#else
  const bool avx2 = false;
#endif
  for (int level = 0; level < std::min(3, pyramid.num_levels()); ++level) {
    const PyramidLevel& lv = pyramid.level(level);
    std::vector<Candidate>& c = candidates_[level];
    std::vector<int>& rows = row_start_[level];
    c.clear();
    rows.assign(static_cast<size_t>(lv.height) + 1, 0);
#if DVIO_SELECTOR_AVX2
    if (avx2) {
      // The scalar loop's columns: x = lx << level in [border, w - border), lx < width - 1.
      const int step = 1 << level;
      const int lx0 = (border + step - 1) >> level;
      const int lx1 = std::min(lv.width - 1, (std::max(0, w - border) + step - 1) >> level);
      column_t2_.assign(static_cast<size_t>(std::max(lv.width, 1)), 0.f);
      passing_.resize(static_cast<size_t>(std::max(lv.width, 1)));
      const float* t_row_of_columns = nullptr;
      for (int ly = 0; ly < lv.height; ++ly) {
        rows[ly] = static_cast<int>(c.size());
        const int y = ly << level;
        if (y < border || y >= h - border || ly >= lv.height - 1 || lx0 >= lx1) continue;
        const float* t_row = &thresholds_[static_cast<size_t>(block_of_y_[y]) * blocks_x_];
        if (t_row != t_row_of_columns) {  // a new block row: t^2 per column as the loop computes it
          for (int lx = lx0; lx < lx1; ++lx) {
            const float t = t_row[block_of_x_[lx << level]] * factors[level];
            column_t2_[lx] = t * t;
          }
          t_row_of_columns = t_row;
        }
        const float* g2 = &lv.grad_sq[static_cast<size_t>(ly) * lv.width];
        const int n = PassingColumnsAvx2(g2, column_t2_.data(), lx0, lx1, passing_.data());
        for (int k = 0; k < n; ++k) {
          const int lx = passing_[k];
          const Eigen::Vector3f& v = lv.data[ly * lv.width + lx];
          c.push_back({lx, v[1], v[2], 1e-3f * std::sqrt(g2[lx])});
        }
      }
      rows[lv.height] = static_cast<int>(c.size());
      continue;
    }
#endif
    // Level-l pixel (lx, ly) is the original scan's level-0 pixel (lx << l, ly << l): every
    // cell origin is a multiple of 2^l (cells of 2^l d at level l), its step 2^l.
    for (int ly = 0; ly < lv.height; ++ly) {
      rows[ly] = static_cast<int>(c.size());
      const int y = ly << level;
      if (y < border || y >= h - border || ly >= lv.height - 1) continue;
      const float* t_row = &thresholds_[static_cast<size_t>(block_of_y_[y]) * blocks_x_];
      for (int lx = 0; lx < lv.width - 1; ++lx) {
        const int x = lx << level;
        if (x >= w - border) break;
        if (x < border) continue;
        const float t = t_row[block_of_x_[x]] * factors[level];
        const float g2 = lv.grad_sq[ly * lv.width + lx];
        if (g2 <= t * t) continue;
        const Eigen::Vector3f& v = lv.data[ly * lv.width + lx];
        c.push_back({lx, v[1], v[2], 1e-3f * std::sqrt(g2)});
      }
    }
    rows[lv.height] = static_cast<int>(c.size());
  }
}

std::vector<SelectedPixel> PixelSelector::SelectWithPotential(const ImagePyramid& pyramid,
                                                              int d) const {
  const PyramidLevel& l0 = pyramid.level(0);
  const int w = l0.width, h = l0.height;
  // The cells' random directions: every call draws the same sequence from options_.seed
  // (cell by cell in visiting order), so (cos, sin) of draw i is computed once per selector.
  int draws = 0;
  auto next_direction = [&]() -> const Eigen::Vector2f& {
    if (directions_.empty()) direction_rng_.seed(options_.seed);
    while (static_cast<int>(directions_.size()) <= draws) {
      const float a = std::uniform_real_distribution<float>(0.f, 2.f * static_cast<float>(M_PI))(direction_rng_);
      directions_.emplace_back(std::cos(a), std::sin(a));
    }
    return directions_[draws++];
  };
  // Block index of every column and row (block_of_x_, block_of_y_: Select fills them once).
  auto threshold_at = [&](int x, int y) { return thresholds_[block_of_y_[y] * blocks_x_ + block_of_x_[x]]; };
  const float f1 = static_cast<float>(options_.coarse_factor),
              f2 = static_cast<float>(options_.coarse_factor * options_.coarse_factor);
  std::vector<SelectedPixel> out;
  const int border = options_.border;
  // Best candidate of one cell at level 0 (cell [x0, x0 + d) x [y0, y0 + d)).
  // The same cell from the candidate lists: the same pixels in the same order, the same score.
  // The cells visit every row with increasing x (4d blocks, then their 2d blocks, then their
  // d cells, each row major), so one cursor per row only moves forward: it skips what the
  // cell's left edge passed (pixels of cells not scanned at this level) and stops at its right
  // edge.
  for (int level = 0; level < 3 && options_.candidate_lists; ++level) {
    const int n = std::max(0, static_cast<int>(row_start_[level].size()) - 1);
    cursor_[level].assign(row_start_[level].begin(), row_start_[level].begin() + n);
  }
  auto best_in_list = [&](int level, int x0, int y0, int side, const Eigen::Vector2f& dir, SelectedPixel* best) {
    const Candidate* c = candidates_[level].data();
    const std::vector<int>& rows = row_start_[level];
    std::vector<int>& cursor = cursor_[level];
    const int lx0 = x0 >> level, lx1 = (std::min(x0 + side, w) + (1 << level) - 1) >> level;
    const int ly0 = y0 >> level, ly1 = std::min((std::min(y0 + side, h) + (1 << level) - 1) >> level,
                                                static_cast<int>(cursor.size()));
    float best_score = 0.f;
    int best_index = -1, best_ly = 0;
    for (int ly = ly0; ly < ly1; ++ly) {
      int i = cursor[ly];
      const int end = rows[ly + 1];
      while (i < end && c[i].lx < lx0) ++i;
      for (; i < end && c[i].lx < lx1; ++i) {
        const float score = std::abs(c[i].gx * dir.x() + c[i].gy * dir.y()) + c[i].g_term;
        if (score > best_score) {
          best_score = score;
          best_index = i;
          best_ly = ly;
        }
      }
      cursor[ly] = i;
    }
    if (best_index < 0) return false;
    best->x = c[best_index].lx << level;
    best->y = best_ly << level;
    best->level = level;
    best->grad_norm = std::sqrt(l0.grad_sq[best->y * w + best->x]);
    return true;
  };
  auto best_in_cell = [&](int level, int x0, int y0, int side, float factor, const Eigen::Vector2f& dir,
                          SelectedPixel* best) {
    if (options_.candidate_lists) return best_in_list(level, x0, y0, side, dir, best);
    const PyramidLevel& lv = pyramid.level(level);
    float best_score = 0.f;
    bool found = false;
    const int step = 1 << level;
    // Bounded by the image: a large potential (few points wanted of a rich image) makes
    // cells far larger than the image, and scanning their outside hung a run for minutes.
    const int y_end = std::min(y0 + side, h - border), x_end = std::min(x0 + side, w - border);
    for (int y = y0; y < y_end; y += step) {
      for (int x = x0; x < x_end; x += step) {
        if (x < border || y < border || x >= w - border || y >= h - border) continue;
        const int lx = x >> level, ly = y >> level;
        if (lx >= lv.width - 1 || ly >= lv.height - 1) continue;
        const float t = threshold_at(x, y) * factor;
        const float g2 = lv.grad_sq[ly * lv.width + lx];
        if (g2 <= t * t) continue;
        const Eigen::Vector3f& v = lv.data[ly * lv.width + lx];
        const float score = std::abs(v[1] * dir.x() + v[2] * dir.y()) + 1e-3f * std::sqrt(g2);
        if (score > best_score) {
          best_score = score;
          best->x = x;
          best->y = y;
          best->level = level;
          found = true;
        }
      }
    }
    if (found) best->grad_norm = std::sqrt(l0.grad_sq[best->y * w + best->x]);
    return found;
  };
  const int num_levels = pyramid.num_levels();
  for (int y4 = 0; y4 < h; y4 += 4 * d) {
    for (int x4 = 0; x4 < w; x4 += 4 * d) {
      bool any4 = false;
      for (int y2 = y4; y2 < std::min(h, y4 + 4 * d); y2 += 2 * d) {
        for (int x2 = x4; x2 < std::min(w, x4 + 4 * d); x2 += 2 * d) {
          bool any2 = false;
          for (int y1 = y2; y1 < std::min(h, y2 + 2 * d); y1 += d) {
            for (int x1 = x2; x1 < std::min(w, x2 + 2 * d); x1 += d) {
              const Eigen::Vector2f& dir = next_direction();
              SelectedPixel p;
              if (best_in_cell(0, x1, y1, d, 1.f, dir, &p)) {
                out.push_back(p);
                any2 = true;
              }
            }
          }
          if (!any2 && num_levels > 1) {
            const Eigen::Vector2f& dir = next_direction();
            SelectedPixel p;
            if (best_in_cell(1, x2, y2, 2 * d, f1, dir, &p)) {
              out.push_back(p);
              any2 = true;
            }
          }
          any4 = any4 || any2;
        }
      }
      if (!any4 && num_levels > 2) {
        const Eigen::Vector2f& dir = next_direction();
        SelectedPixel p;
        if (best_in_cell(2, x4, y4, 4 * d, f2, dir, &p)) {
          out.push_back(p);
        }
      }
    }
  }
  return out;
}

std::vector<SelectedPixel> PixelSelector::Select(const ImagePyramid& pyramid, int target) const {
  if (target <= 0) target = options_.target_points;
  ComputeThresholds(pyramid.level(0));
  const PyramidLevel& l0 = pyramid.level(0);
  block_of_x_.resize(l0.width);
  block_of_y_.resize(l0.height);
  for (int x = 0; x < l0.width; ++x) block_of_x_[x] = std::min(blocks_x_ - 1, x / options_.histogram_block);
  for (int y = 0; y < l0.height; ++y) block_of_y_[y] = std::min(blocks_y_ - 1, y / options_.histogram_block);
  if (options_.candidate_lists) BuildCandidateLists(pyramid);
  const double d_max = static_cast<double>(std::max(l0.width, l0.height));
  double d = options_.initial_potential;
  if (options_.warm_start && last_potential_ > 0 && last_target_ > 0) {
    d = std::clamp(std::round(last_potential_ * std::sqrt(static_cast<double>(last_target_) / target)), 1.0, d_max);
  }
  std::vector<SelectedPixel> pts = SelectWithPotential(pyramid, static_cast<int>(d));
  last_passes_ = 1;
  for (int r = 0; r < options_.max_recursions; ++r) {
    const double have = static_cast<double>(pts.size());
    if (have > 0.8 * target && have < 1.25 * target) break;
    // count ~ area / d^2  ->  d' = d sqrt(have / target).
    double next = have > 0 ? d * std::sqrt(have / target) : d * 0.5;
    next = std::clamp(next, 1.0, d_max);
    if (static_cast<int>(std::lround(next)) == static_cast<int>(std::lround(d))) {
      if (have < target && d > 1.0) next = d - 1.0;
      else if (have > target) next = d + 1.0;
      else break;
    }
    // The nudge may leave [1, d_max]: d = 1.43 - 1 gave a cell side of 0, and the cell loops
    // never advanced (a `dvio run` on a field-scene replay hung; PixelSelectorTest).
    next = std::clamp(next, 1.0, d_max);
    if (static_cast<int>(std::lround(next)) == static_cast<int>(std::lround(d))) break;
    d = next;
    pts = SelectWithPotential(pyramid, static_cast<int>(std::lround(d)));
    ++last_passes_;
  }
  last_potential_ = static_cast<int>(std::lround(d));
  last_target_ = target;
  if (pts.size() > 1.25 * target) {
    // Deterministic thinning that keeps the spatial spread (random subset).
    std::mt19937 rng(options_.seed + 17);
    std::shuffle(pts.begin(), pts.end(), rng);
    pts.resize(target);
    std::sort(pts.begin(), pts.end(), [](const SelectedPixel& a, const SelectedPixel& b) {
      return a.y != b.y ? a.y < b.y : a.x < b.x;
    });
  }
  return pts;
}

}  // namespace dvio
