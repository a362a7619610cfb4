// frontend/image_preprocessor.h: the fused kernel (one correction pass + exact bilinear
// undistortion) against a double-precision reference of I' = G^-1(I) / V resampled through
// the undistortion map, and against the original kernel (Apply + cv::remap, which OpenCV
// quantizes to 1/32 pixel).
#include "dvio/frontend/image_preprocessor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "tests/frontend/test_scene.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

struct Errors {
  double max_abs = 0.0, mean_abs = 0.0;
};

Errors Compare(const cv::Mat& a, const cv::Mat& b) {
  Errors e;
  for (int y = 0; y < a.rows; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      const double d = std::abs(static_cast<double>(a.at<float>(y, x)) - b.at<float>(y, x));
      e.max_abs = std::max(e.max_abs, d);
      e.mean_abs += d;
    }
  }
  e.mean_abs /= static_cast<double>(a.total());
  return e;
}

// Bilinear in double of the corrected source at every map position.
cv::Mat Reference(const cv::Mat& raw, const PhotometricCalibration& calib, const Undistorter& u) {
  auto corrected = [&](int x, int y) {
    double v = calib.inverse_response()[raw.at<uint8_t>(y, x)];
    if (calib.has_vignette()) v /= calib.vignette().at<float>(y, x);
    return v;
  };
  cv::Mat out(u.map_x().size(), CV_32F);
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      const double sx = u.map_x().at<float>(y, x), sy = u.map_y().at<float>(y, x);
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      const double fx = sx - x0, fy = sy - y0;
      out.at<float>(y, x) = static_cast<float>(
          (1 - fy) * ((1 - fx) * corrected(x0, y0) + fx * corrected(x0 + 1, y0)) +
          fy * ((1 - fx) * corrected(x0, y0 + 1) + fx * corrected(x0 + 1, y0 + 1)));
    }
  }
  return out;
}

// Vignette only (the EuRoC-replay case: no response file), a gamma-like inverse response +
// vignette, neither; the files are written into dir.
std::vector<PhotometricCalibration> ThreeCalibrations(const std::filesystem::path& dir, const cv::Mat& vignette16) {
  {
    std::ofstream f(dir / "pcalib.txt");
    for (int i = 0; i < 256; ++i) f << 255.0 * std::pow(i / 255.0, 1.5) << " ";
  }
  cv::imwrite((dir / "vignette.png").string(), vignette16);
  return {PhotometricCalibration::Load("", (dir / "vignette.png").string()),
          PhotometricCalibration::Load((dir / "pcalib.txt").string(), (dir / "vignette.png").string()),
          PhotometricCalibration()};
}

TEST(ImagePreprocessorTest, FusedKernelIsTheExactBilinearValue) {
  const PinholeRadtanCamera src(752, 480, 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                0.00019359, 1.76187114e-05);
  const testing::TestRoom room(5, 0.3);
  cv::Mat raw;
  room.Render(src, SE3(SO3(), Eigen::Vector3d(0.2, 0.1, 0.0))).convertTo(raw, CV_8U);
  // A radial vignette falling to 0.45 in the corners.
  cv::Mat v(480, 752, CV_16U);
  for (int y = 0; y < v.rows; ++y) {
    for (int x = 0; x < v.cols; ++x) {
      const double r2 = (std::pow(x - 376.0, 2) + std::pow(y - 240.0, 2)) / (450.0 * 450.0);
      v.at<uint16_t>(y, x) = static_cast<uint16_t>(65535.0 / std::pow(1.0 + 0.3 * r2, 2));
    }
  }
  const testing::TempDir temp;
  const std::vector<PhotometricCalibration> calibs = ThreeCalibrations(temp.Path(), v);
  for (size_t c = 0; c < calibs.size(); ++c) {
    ImagePreprocessorOptions fused, original;
    fused.kernel = PreprocessKernel::kFused;
    original.kernel = PreprocessKernel::kOpenCv;
    const ImagePreprocessor a(src, 640, 480, calibs[c], fused), b(src, 640, 480, calibs[c], original);
    const cv::Mat out_fused = a.Process(raw), out_original = b.Process(raw);
    ASSERT_EQ(out_fused.type(), CV_32FC1);
    ASSERT_EQ(out_fused.size(), cv::Size(640, 480));
    const cv::Mat ref = Reference(raw, calibs[c], Undistorter(src, a.target()));
    const Errors ef = Compare(out_fused, ref), eo = Compare(out_original, ref), d = Compare(out_fused, out_original);
    // Float rounding of values up to ~570 (255 / 0.45).
    EXPECT_LT(ef.max_abs, 2e-3) << "calibration " << c;
    // The original's 1/32-pixel weights: up to gradient / 64 per pixel, so clearly larger.
    EXPECT_GT(eo.mean_abs, 10.0 * ef.mean_abs) << "calibration " << c;
    EXPECT_LT(d.mean_abs, 0.5) << "calibration " << c;
    EXPECT_LT(d.max_abs, 10.0) << "calibration " << c;
  }
  // A vignette of another size is reported by Process in both kernels, as before.
  cv::imwrite((std::filesystem::path(temp.Path()) / "small.png").string(), cv::Mat(10, 10, CV_16U, cv::Scalar(1000)));
  const PhotometricCalibration small = PhotometricCalibration::Load("", (std::filesystem::path(temp.Path()) / "small.png").string());
  for (const PreprocessKernel k : {PreprocessKernel::kFused, PreprocessKernel::kOpenCv}) {
    ImagePreprocessorOptions o;
    o.kernel = k;
    const ImagePreprocessor p(src, 640, 480, small, o);
    EXPECT_THROW(p.Process(raw), std::invalid_argument);
    EXPECT_THROW(p.Process(cv::Mat(480, 752, CV_8UC3)), std::invalid_argument);
  }
}

// Undistorter::UndistortTables (the default opencv kernel's undistortion) against cv::remap
// itself, bit for bit: the cropped EuRoC cam0 target (every pixel inside), a wider target
// whose map leaves the source (the constant-0 border, partly outside 2x2 blocks), random
// values over a large range and the rendered room; and the whole opencv kernel with
// remap_tables on and off for three photometric calibrations.
TEST(ImagePreprocessorTest, RemapTablesGiveCvRemapsBits) {
  const PinholeRadtanCamera src(752, 480, 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                0.00019359, 1.76187114e-05);
  const PinholeCamera crop = MakeCroppedPinhole(src, 640, 480);
  const PinholeCamera wide(700, 500, 0.6 * crop.fx(), 0.6 * crop.fy(), 349.5, 249.5);
  const testing::TestRoom room(5, 0.3);
  cv::Mat rendered;
  room.Render(src, SE3(SO3(), Eigen::Vector3d(0.2, 0.1, 0.0))).convertTo(rendered, CV_32F);
  cv::Mat noise(480, 752, CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, -300.0, 900.0);
  int compared = 0, border_pixels = 0;
  for (const PinholeCamera& target : {crop, wide}) {
    const Undistorter u(src, target);
    for (const cv::Mat& image : {rendered, noise}) {
      const cv::Mat a = u.UndistortTables(image), b = u.Undistort(image);
      ASSERT_EQ(a.type(), CV_32FC1);
      ASSERT_EQ(a.size(), b.size());
      ASSERT_TRUE(a.isContinuous() && b.isContinuous());
      int differ = 0;
      for (size_t i = 0; i < a.total(); ++i) differ += std::memcmp(a.ptr<float>(0) + i, b.ptr<float>(0) + i, 4) != 0;
      EXPECT_EQ(differ, 0) << target.width() << "x" << target.height();
      ++compared;
    }
    if (&target == &crop) continue;
    for (int y = 0; y < u.map_x().rows; ++y) {
      for (int x = 0; x < u.map_x().cols; ++x) {
        const float mx = u.map_x().at<float>(y, x);
        border_pixels += mx > -5.0f && (mx < 0.0f || mx > 750.0f);
      }
    }
  }
  EXPECT_EQ(compared, 4);
  EXPECT_GT(border_pixels, 50);  // the wide target reaches the source's edge columns
  // Another type or size falls back to cv::remap.
  const Undistorter u(src, crop);
  cv::Mat raw8;
  rendered.convertTo(raw8, CV_8U);
  EXPECT_EQ(cv::norm(u.UndistortTables(raw8), u.Undistort(raw8), cv::NORM_INF), 0.0);
  cv::Mat v(480, 752, CV_16U);
  for (int y = 0; y < v.rows; ++y) {
    for (int x = 0; x < v.cols; ++x) v.at<uint16_t>(y, x) = static_cast<uint16_t>(30000 + 20 * x + 7 * y);
  }
  const testing::TempDir temp;
  const std::vector<PhotometricCalibration> calibs = ThreeCalibrations(temp.Path(), v);
  for (size_t c = 0; c < calibs.size(); ++c) {
    ImagePreprocessorOptions tables, remap;
    remap.remap_tables = false;
    ASSERT_TRUE(tables.remap_tables && tables.kernel == PreprocessKernel::kOpenCv);  // the defaults
    const ImagePreprocessor a(src, 640, 480, calibs[c], tables), b(src, 640, 480, calibs[c], remap);
    const cv::Mat oa = a.Process(raw8), ob = b.Process(raw8);
    ASSERT_EQ(oa.size(), ob.size());
    EXPECT_EQ(std::memcmp(oa.ptr<float>(0), ob.ptr<float>(0), oa.total() * sizeof(float)), 0) << "calibration " << c;
  }
}

// The vignette division by AVX2 (Apply's avx2, preprocess.avx2_vignette, default) against
// the SSE loop, bit for bit: a smooth vignette with and without a response on random bytes,
// an odd-width image (the scalar tail) with a random vignette down to its 1e-3 floor, and the
// whole default kernel with the option on and off.
TEST(ImagePreprocessorTest, Avx2VignetteDivisionGivesTheSameBits) {
  cv::Mat v(480, 752, CV_16U);
  for (int y = 0; y < v.rows; ++y) {
    for (int x = 0; x < v.cols; ++x) v.at<uint16_t>(y, x) = static_cast<uint16_t>(30000 + 20 * x + 7 * y);
  }
  const testing::TempDir temp;
  const std::vector<PhotometricCalibration> calibs = ThreeCalibrations(temp.Path(), v);
  cv::Mat raw(480, 752, CV_8U);
  cv::RNG rng(3);
  rng.fill(raw, cv::RNG::UNIFORM, 0, 256);
  auto same = [](const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
           std::memcmp(a.ptr<float>(0), b.ptr<float>(0), a.total() * sizeof(float)) == 0;
  };
  for (size_t c = 0; c < calibs.size(); ++c) EXPECT_TRUE(same(calibs[c].Apply(raw, true), calibs[c].Apply(raw, false))) << c;
  cv::Mat odd_v(7, 101, CV_16U), odd(7, 101, CV_8U);
  rng.fill(odd_v, cv::RNG::UNIFORM, 0, 65536);
  rng.fill(odd, cv::RNG::UNIFORM, 0, 256);
  cv::imwrite((std::filesystem::path(temp.Path()) / "odd_vignette.png").string(), odd_v);
  const PhotometricCalibration odd_calib = PhotometricCalibration::Load("", (std::filesystem::path(temp.Path()) / "odd_vignette.png").string());
  EXPECT_TRUE(same(odd_calib.Apply(odd, true), odd_calib.Apply(odd, false)));
  const PinholeRadtanCamera src(752, 480, 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                0.00019359, 1.76187114e-05);
  ImagePreprocessorOptions on, off;
  off.avx2_vignette = false;
  ASSERT_TRUE(on.avx2_vignette);  // the default
  const ImagePreprocessor a(src, 640, 480, calibs[0], on), b(src, 640, 480, calibs[0], off);
  EXPECT_TRUE(same(a.Process(raw), b.Process(raw)));
}

}  // namespace
}  // namespace dvio
