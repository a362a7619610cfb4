// Mipmapped gray textures with trilinear, anisotropic sampling (Williams, "Pyramidal
// parametrics", SIGGRAPH 1983; footprint-assembly anisotropy: Schilling et al., "Texram",
// IEEE CG&A 1996): the pixel footprint in texels, from ray differentials (Igehy, SIGGRAPH
// 1999), selects the pyramid level of the minor axis and up to `max_taps` trilinear taps
// along the major axis, so magnified and grazing surfaces neither alias nor over-blur.
// Addressing is mirrored repeat, which tiles a photograph without seams.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dvio::synth {

class MipmapTexture {
 public:
  // `image`: 8-bit gray or colour (converted to gray), values mapped to [0, 1]. `name` is
  // kept for reports (file name or "procedural:<seed>").
  MipmapTexture(const cv::Mat& image, std::string name);

  // Filtered value at level-0 texel coordinates (u, v) (texel centres at integers) with
  // the footprint Jacobian d_uv_d_pixel (columns: d(u,v)/dx and d(u,v)/dy, in texels per
  // pixel). `max_taps` >= 1 bounds the anisotropic taps.
  float Sample(double u, double v, const Eigen::Vector2d& d_uv_d_x,
               const Eigen::Vector2d& d_uv_d_y, int max_taps) const;
  // Trilinear lookup at a continuous level of detail (0 = full resolution).
  float SampleLod(double u, double v, double lod) const;

  int width() const { return levels_.front().cols; }
  int height() const { return levels_.front().rows; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  const std::string& name() const { return name_; }

 private:
  float Bilinear(int level, double u, double v) const;

  std::vector<cv::Mat> levels_;  // CV_32F, level l has size ceil(size / 2^l)
  std::string name_;
};

// A deterministic procedural texture (size x size, 8-bit): multi-octave value noise plus
// random rectangles, discs and strokes, for machines without the photographs.
cv::Mat ProceduralTexture(int size, uint64_t seed);

// Loads `directory`/`file` as a texture; when the file is missing or unreadable returns a
// procedural texture seeded by `fallback_seed` (the name says which was used).
std::shared_ptr<const MipmapTexture> LoadTextureOrProcedural(const std::string& directory,
                                                             const std::string& file,
                                                             uint64_t fallback_seed);

}  // namespace dvio::synth
