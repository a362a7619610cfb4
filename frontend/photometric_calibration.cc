// Photometric correction I' = G^-1(I) / V (DSO TPAMI 2018, eq. 1; pcalib format of the
// TUM monoVO dataset).
#include "dvio/frontend/photometric_calibration.h"

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "dvio/frontend/cpu_features.h"
#include "dvio/io/text_parsing.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define DVIO_PHOTOMETRIC_AVX2 1
#else
#define DVIO_PHOTOMETRIC_AVX2 0
#endif

namespace dvio {
namespace {

#if DVIO_PHOTOMETRIC_AVX2
// o[x] /= v[x] for x < n, 8 per vdivps (IEEE division per lane: the scalar loop's values).
__attribute__((target("avx2"))) void DivideAvx2(float* o, const float* v, int n) {
  int x = 0;
  for (; x + 8 <= n; x += 8) _mm256_storeu_ps(o + x, _mm256_div_ps(_mm256_loadu_ps(o + x), _mm256_loadu_ps(v + x)));
  for (; x < n; ++x) o[x] /= v[x];
}
#endif

}  // namespace

PhotometricCalibration::PhotometricCalibration() {
  for (int i = 0; i < 256; ++i) inverse_response_[i] = static_cast<float>(i);
}

PhotometricCalibration PhotometricCalibration::LoadResponse(std::istream& in, const std::string& name) {
  PhotometricCalibration calib;
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    // Strict and finite: std::stod took "inf", and an infinite last value made every
    // rescaled entry 0 or NaN without an error.
    double v = 0.0;
    if (!ParseDouble(token, &v) || !std::isfinite(v)) {
      throw std::runtime_error(name + ": value " + std::to_string(values.size() + 1) +
                               " '" + token + "' is not a finite number");
    }
    values.push_back(v);
  }
  if (values.size() != 256) {
    throw std::runtime_error(name + ": expected 256 inverse-response values, got " +
                             std::to_string(values.size()));
  }
  for (int i = 0; i < 256; ++i) {
    if (i > 0 && !(values[i] >= values[i - 1])) {
      throw std::runtime_error(name + ": inverse response not monotonic at value " +
                               std::to_string(i + 1));
    }
  }
  // Rescale to [0, 255] as DSO does.
  const double lo = values.front(), hi = values.back();
  if (!(hi > lo)) throw std::runtime_error(name + ": constant inverse response");
  if (!std::isfinite(hi - lo)) throw std::runtime_error(name + ": inverse response range overflows a double");
  for (int i = 0; i < 256; ++i) {
    calib.inverse_response_[i] = static_cast<float>(255.0 * (values[i] - lo) / (hi - lo));
  }
  calib.has_response_ = true;
  return calib;
}

PhotometricCalibration PhotometricCalibration::Load(const std::string& pcalib_path,
                                                    const std::string& vignette_path) {
  PhotometricCalibration calib;
  if (!pcalib_path.empty()) {
    std::ifstream in(pcalib_path);
    if (!in) throw std::runtime_error(pcalib_path + ": cannot open photometric calibration");
    calib = LoadResponse(in, pcalib_path);
  }
  if (!vignette_path.empty()) {
    const cv::Mat v = cv::imread(vignette_path, cv::IMREAD_UNCHANGED);
    if (v.empty() || v.channels() != 1) {
      throw std::runtime_error(vignette_path + ": cannot read a single-channel vignette image");
    }
    cv::Mat vf;
    v.convertTo(vf, CV_32F);
    double max_value = 0.0;
    cv::minMaxLoc(vf, nullptr, &max_value);
    if (!(max_value > 0.0)) throw std::runtime_error(vignette_path + ": vignette is all zero");
    vf /= max_value;
    cv::max(vf, 1e-3, vf);  // avoid division blow-up in black corners
    calib.vignette_ = vf;
  }
  return calib;
}

cv::Mat PhotometricCalibration::Apply(const cv::Mat& image_8u, bool avx2) const {
  if (image_8u.type() != CV_8UC1) {
    throw std::invalid_argument("PhotometricCalibration::Apply: expected an 8-bit grey image");
  }
  if (!vignette_.empty() && vignette_.size() != image_8u.size()) {
    throw std::invalid_argument("PhotometricCalibration::Apply: vignette is " +
                                std::to_string(vignette_.cols) + "x" + std::to_string(vignette_.rows) +
                                ", image is " + std::to_string(image_8u.cols) + "x" +
                                std::to_string(image_8u.rows));
  }
  cv::Mat out(image_8u.size(), CV_32F);
#if DVIO_PHOTOMETRIC_AVX2
  const bool lanes = avx2 && !vignette_.empty() && CpuHasAvx2();
#else
  const bool lanes = false;
  (void)avx2;
#endif
  for (int y = 0; y < image_8u.rows; ++y) {
    const uint8_t* in = image_8u.ptr<uint8_t>(y);
    float* o = out.ptr<float>(y);
    if (has_response_) {
      for (int x = 0; x < image_8u.cols; ++x) o[x] = inverse_response_[in[x]];
    } else {  // the identity table (float(i) at i): the same values, as a vectorizable conversion
      for (int x = 0; x < image_8u.cols; ++x) o[x] = static_cast<float>(in[x]);
    }
    // A separate pass so that the (correctly rounded, so per element the same) divisions
    // vectorize.
    if (vignette_.empty()) continue;
    const float* vig = vignette_.ptr<float>(y);
#if DVIO_PHOTOMETRIC_AVX2
    if (lanes) {
      DivideAvx2(o, vig, image_8u.cols);
      continue;
    }
#endif
    for (int x = 0; x < image_8u.cols; ++x) o[x] /= vig[x];
  }
  return out;
}

}  // namespace dvio
