// DSO pixel selection (Engel et al., TPAMI 2018, sec. IV-D "Candidate Point Selection"):
//  1. The image is split into blocks of `histogram_block` pixels; in each block the
//     threshold is the `gradient_quantile` of |grad I| plus `gradient_offset`, then
//     smoothed over the 3x3 neighbouring blocks (adaptive to local contrast).
//  2. The image is split into cells of d x d pixels (d = the "potential"); in each cell the
//     pixel with the largest gradient component along a random direction that exceeds the
//     threshold is selected. A cell with none tries pyramid level 1 on 2d x 2d cells with
//     a lower threshold, then level 2 on 4d x 4d cells (points on weak edges, spread out).
//  3. Density control: d is adapted from the obtained count (count ~ 1/d^2) and the
//     selection repeated, up to `max_recursions` times; if still more than 1.25x the
//     target, a deterministic random subset is kept. With `warm_start` the first d is the
//     previous call's final one (DSO keeps its currentPotential between keyframes), scaled
//     by sqrt(previous target / target); the first call starts from `initial_potential`.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/frontend/image_pyramid.h"

namespace dvio {

struct PixelSelectorOptions {
  int target_points = 2000;        // wanted number of points (count)
  int histogram_block = 32;        // block side of the adaptive threshold (pixels)
  double gradient_quantile = 0.5;  // quantile of |grad| per block (0..1)
  double gradient_offset = 7.0;    // added to the quantile (intensity units per pixel)
  double coarse_factor = 0.75;     // threshold factor per coarser level (DSO: 0.75)
  int initial_potential = 3;       // initial cell side d (pixels)
  int max_recursions = 2;          // density-control iterations
  // Start each call's density control from the previous call's final cell side (DSO's
  // currentPotential) instead of initial_potential. On the ten EuRoC-replay segments the
  // keyframes' final d is 10-13 px for 1500 points; from d = 3 every keyframe ran the
  // selection three times (d = 3, then two corrections), the first the most expensive.
  bool warm_start = true;
  int border = 4;                  // pixels kept free at the image border
  uint32_t seed = 1;               // random directions and thinning (deterministic)
  // true: the pixels above each level's threshold are listed once per Select (per row, with
  // their score terms) and every potential's cells scan those lists; false: the original
  // scan of every cell's pixels at every potential. The same selection either way (tested).
  bool candidate_lists = true;
  // With candidate_lists: each row's threshold test g^2 > t^2 done 8 columns per AVX2 compare
  // (where the CPU has AVX2; t^2 per column computed once per threshold block row as the
  // scalar loop computes it), the passing columns taken from the compare mask in x order.
  // The same lists either way (tested).
  bool avx2_lists = true;
  // The thresholds' |grad| histograms row by row: each row's bins min(49, int(sqrt(g^2)))
  // computed 8 columns per AVX2 sqrt + truncation where the CPU has AVX2 (the same correctly
  // rounded sqrt as std::sqrt), counted into every block's histogram (four interleaved tables
  // per block: no store-forwarding chain); false: the original per-block loop. The same
  // thresholds either way (tested); a NaN or infinite gradient counts in bin 49 (the
  // original indexed outside its histogram).
  bool fast_thresholds = true;

  template <typename V>
  void VisitFields(V& v) {
    v("target_points", target_points, "points", "wanted number of points", opt::Min(1));
    v("histogram_block", histogram_block, "px", "block side of the adaptive threshold", opt::Min(1));
    v("gradient_quantile", gradient_quantile, "-", "quantile of |grad| per block", opt::Min(0), opt::Max(1));
    v("gradient_offset", gradient_offset, "intensity/px", "added to the quantile");
    v("coarse_factor", coarse_factor, "-", "threshold factor per coarser level (DSO 0.75)", opt::Above(0));
    v("initial_potential", initial_potential, "px", "initial cell side", opt::Min(1));
    v("max_recursions", max_recursions, "iterations", "density-control iterations", opt::Min(0));
    v("warm_start", warm_start, "", "start from the previous call's final cell side (DSO's currentPotential)");
    v("border", border, "px", "kept free at the image border", opt::Min(0));
    v("seed", seed, "", "random directions and thinning (deterministic)");
    v("candidate_lists", candidate_lists, "", "scan per-level lists of above-threshold pixels (same selection)");
    v("avx2_lists", avx2_lists, "", "candidate lists' threshold test by AVX2 compares (same lists)");
    v("fast_thresholds", fast_thresholds, "", "threshold histograms row by row, AVX2 bins (same thresholds)");
  }
};

struct SelectedPixel {
  int x = 0;              // level-0 pixel
  int y = 0;
  int level = 0;          // pyramid level whose test selected it (0, 1 or 2)
  float grad_norm = 0.f;  // |grad I| at level 0
};

class PixelSelector {
 public:
  explicit PixelSelector(const PixelSelectorOptions& options = {}) : options_(options) {}

  // Selects about `target` (<= 0: options.target_points) pixels of pyramid level 0. With
  // options.warm_start the result depends on the previous call's final cell side (the calls'
  // order matters; the same sequence of calls gives the same results).
  std::vector<SelectedPixel> Select(const ImagePyramid& pyramid, int target = 0) const;

  // Per-block smoothed thresholds of the last call (row major, for tests and plots).
  const std::vector<float>& thresholds() const { return thresholds_; }
  int last_potential() const { return last_potential_; }
  // Selection passes (cell sides tried) of the last call: 1 + the density corrections.
  int last_passes() const { return last_passes_; }

 private:
  void ComputeThresholds(const PyramidLevel& level0) const;
  // fast_thresholds: the per-block quantiles into raw_thresholds_ (before the 3x3 smoothing).
  void BlockQuantilesByRows(const PyramidLevel& level0) const;
  void BuildCandidateLists(const ImagePyramid& pyramid) const;
  std::vector<SelectedPixel> SelectWithPotential(const ImagePyramid& pyramid, int potential) const;

  PixelSelectorOptions options_;
  mutable std::vector<float> thresholds_;
  mutable int blocks_x_ = 0, blocks_y_ = 0;
  mutable int last_potential_ = 0;
  mutable int last_target_ = 0;  // the target of the call that left last_potential_
  mutable int last_passes_ = 0;
  mutable std::vector<int> block_of_x_, block_of_y_;  // threshold block per column / row (scratch)
  // Candidate lists (candidate_lists): per level, the pixels that pass every test of the
  // original scan, row by row in x order (row_start_[l][ly] .. row_start_[l][ly + 1]).
  struct Candidate {
    int lx;         // level-l column
    float gx, gy;   // level-l gradient
    float g_term;   // 1e-3 |grad| (the score's tie-breaker)
  };
  mutable std::vector<Candidate> candidates_[3];
  mutable std::vector<int> row_start_[3];
  mutable std::vector<int> cursor_[3];
  mutable std::vector<float> column_t2_;  // avx2_lists: t^2 per column of one level and block row
  mutable std::vector<int> passing_;      // avx2_lists: one row's passing columns
  mutable std::vector<float> raw_thresholds_;  // per block, before smoothing (scratch)
  mutable std::vector<int> row_bins_;          // fast_thresholds: one row's histogram bins
  mutable std::vector<int> block_hist_;        // fast_thresholds: 4 tables x blocks x 64 bins
  // (cos, sin) of the cells' random directions, draw by draw from options_.seed.
  mutable std::vector<Eigen::Vector2f> directions_;
  mutable std::mt19937 direction_rng_;  // per row: the next candidate a cell will look at
};

}  // namespace dvio
