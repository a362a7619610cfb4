// Image statistics to compare synthetic and real frames, and a labelled contact sheet.
//
// Gradients as in DSO (Engel et al., TPAMI 2018, sec. 3.1 and its PixelSelector):
// central differences g = 0.5 (I(x+1) - I(x-1)), |g| = sqrt(gx^2 + gy^2). DSO's adaptive
// threshold per 32 x 32 block is the block's median |g| plus 7 gray levels
// (setting_minGradHistCut = 0.5, setting_minGradHistAdd = 7); the fraction of pixels
// above it says how much of the image the direct frontend can use. (DSO additionally
// smooths the block thresholds over 3 x 3 blocks; not done here.)
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dvio::synth {

struct GradientStats {
  double mean_intensity = 0.0;      // [gray levels]
  double std_intensity = 0.0;       // [gray levels]
  double mean_gradient = 0.0;       // mean |g| [gray levels / px]
  double fraction_above_7 = 0.0;    // |g| > 7
  double fraction_above_dso = 0.0;  // |g| > block median + 7 (DSO's threshold)
  int num_images = 0;
};

// Statistics of one 8-bit gray image (a 1-pixel border is excluded).
GradientStats ComputeGradientStats(const cv::Mat& gray);
// Mean of per-image statistics over the 8-bit gray PNGs listed (unreadable files throw).
GradientStats ComputeGradientStats(const std::vector<std::string>& image_paths);
// One line "label: mean_intensity ... fraction_above_dso ..." for reports.
std::string FormatGradientStats(const std::string& label, const GradientStats& stats);

// Rows of tiles (each resized to tile_width, aspect kept) with a label in each tile's
// corner; rows may have different lengths.
cv::Mat MakeContactSheet(const std::vector<std::vector<std::pair<std::string, cv::Mat>>>& rows,
                         int tile_width);

}  // namespace dvio::synth
