// Photometric calibration (Engel, Usenko, Cremers, "A Photometrically Calibrated Benchmark
// for Monocular Visual Odometry", 2016; DSO TPAMI 2018, eq. 1): the observed 8-bit value is
// I(x) = G(t V(x) B(x)); dvio feeds the tracker the corrected energy
//   I'(x) = G^-1(I(x)) / V(x)
// (exposure t is folded into the affine brightness). The inverse response G^-1 is read
// from DSO's pcalib.txt (256 numbers on one line, values in [0, 255]); the vignette V from
// a PNG (8 or 16 bit) normalized so that its maximum is 1. Identity when absent.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <istream>
#include <string>

namespace dvio {

class PhotometricCalibration {
 public:
  // Identity: G^-1(v) = v, V = 1.
  PhotometricCalibration();

  // Loads a DSO pcalib file (required unless empty) and an optional vignette image (empty
  // path: no vignette). Throws std::runtime_error naming the file and what is wrong.
  static PhotometricCalibration Load(const std::string& pcalib_path,
                                     const std::string& vignette_path);
  // The inverse response alone from a stream holding a pcalib file's text (256 finite,
  // non-decreasing values); `name` stands for the file in messages.
  static PhotometricCalibration LoadResponse(std::istream& in, const std::string& name);

  bool has_response() const { return has_response_; }
  bool has_vignette() const { return !vignette_.empty(); }
  const std::array<float, 256>& inverse_response() const { return inverse_response_; }
  // CV_32FC1, maximum 1, floor 1e-3; empty when there is none.
  const cv::Mat& vignette() const { return vignette_; }

  // CV_8UC1 image -> CV_32FC1 corrected energy in [0, 255]-ish units. A vignette of another
  // size than the image throws std::invalid_argument. avx2: the vignette division 8 pixels
  // per AVX2 division where the CPU has AVX2 (correctly rounded like the scalar one: the same
  // values); false: 4 per SSE division (the compiler's vectorization).
  cv::Mat Apply(const cv::Mat& image_8u, bool avx2 = true) const;

 private:
  std::array<float, 256> inverse_response_;
  bool has_response_ = false;
  cv::Mat vignette_;  // CV_32FC1, max 1, empty when absent
};

}  // namespace dvio
