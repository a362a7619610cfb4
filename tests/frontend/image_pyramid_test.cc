// Tests of frontend/image_pyramid.h, pixel_selector.h, photometric_calibration.h and
// undistorter.h.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/photometric_calibration.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/frontend/undistorter.h"
#include "tests/frontend/test_scene.h"
#include "tests/support/test_data.h"
#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

TEST(ImagePyramidTest, SizesGradientsAndInterpolationOfARamp) {
  cv::Mat ramp(120, 160, CV_32F);
  for (int y = 0; y < ramp.rows; ++y)
    for (int x = 0; x < ramp.cols; ++x) ramp.at<float>(y, x) = 2.0f * x + 0.5f * y;
  const ImagePyramid pyr(ramp, 6);
  ASSERT_EQ(pyr.num_levels(), 4);  // 160x120, 80x60, 40x30, 20x15 (next would be < 8 high)
  EXPECT_EQ(pyr.level(3).width, 20);
  for (int l = 0; l < pyr.num_levels(); ++l) {
    const PyramidLevel& lv = pyr.level(l);
    const float s = static_cast<float>(1 << l);
    const Eigen::Vector3f v = lv.Interpolate(5.25f, 6.5f);
    EXPECT_NEAR(v[1], 2.0f * s, 1e-3) << l;
    EXPECT_NEAR(v[2], 0.5f * s, 1e-3) << l;
    // Pixel centre convention: level-l pixel u_l is level-0 (u_l + 0.5) 2^l - 0.5.
    const float x0 = (5.25f + 0.5f) * s - 0.5f, y0 = (6.5f + 0.5f) * s - 0.5f;
    EXPECT_NEAR(v[0], 2.0f * x0 + 0.5f * y0, 1e-3) << l;
  }
  EXPECT_THROW(ImagePyramid(cv::Mat(), 3), std::invalid_argument);
}

// The one-pass pyramid (planar intensities, FillLevel) against the original construction
// (interleaved levels, then ComputeGradients over them), kept here as the reference: every
// level's (I, dI/dx, dI/dy) and |grad I|^2 bit for bit, on random values, a non-continuous
// ROI, odd sizes and an 8-bit input.
std::vector<PyramidLevel> ReferencePyramid(const cv::Mat& image, int num_levels) {
  cv::Mat img = image;
  if (image.type() != CV_32FC1) image.convertTo(img, CV_32F);
  auto gradients = [](PyramidLevel* level) {
    const int w = level->width, h = level->height;
    level->grad_sq.assign(static_cast<size_t>(w) * h, 0.0f);
    Eigen::Vector3f* d = level->data.data();
    for (int x = 0; x < w; ++x) {
      d[x][1] = d[x][2] = 0.0f;
      d[(h - 1) * w + x][1] = d[(h - 1) * w + x][2] = 0.0f;
    }
    for (int y = 1; y < h - 1; ++y) {
      Eigen::Vector3f* row = d + y * w;
      row[0][1] = row[0][2] = 0.0f;
      row[w - 1][1] = row[w - 1][2] = 0.0f;
      for (int x = 1; x < w - 1; ++x) {
        const float gx = 0.5f * (row[x + 1][0] - row[x - 1][0]);
        const float gy = 0.5f * (row[x + w][0] - row[x - w][0]);
        row[x][1] = gx;
        row[x][2] = gy;
        level->grad_sq[static_cast<size_t>(y) * w + x] = gx * gx + gy * gy;
      }
    }
  };
  std::vector<PyramidLevel> levels(1);
  levels[0].width = img.cols;
  levels[0].height = img.rows;
  levels[0].data.resize(img.total());
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) levels[0].data[y * img.cols + x] = Eigen::Vector3f(img.at<float>(y, x), 0, 0);
  }
  gradients(&levels[0]);
  while (static_cast<int>(levels.size()) < num_levels) {
    const PyramidLevel prev = levels.back();
    if (prev.width / 2 < 8 || prev.height / 2 < 8) break;
    PyramidLevel next;
    next.width = prev.width / 2;
    next.height = prev.height / 2;
    next.data.resize(static_cast<size_t>(next.width) * next.height);
    for (int y = 0; y < next.height; ++y) {
      for (int x = 0; x < next.width; ++x) {
        const int i = 2 * y * prev.width + 2 * x;
        next.data[y * next.width + x] = Eigen::Vector3f(
            0.25f * (prev.data[i][0] + prev.data[i + 1][0] + prev.data[i + prev.width][0] + prev.data[i + prev.width + 1][0]),
            0, 0);
      }
    }
    gradients(&next);
    levels.push_back(std::move(next));
  }
  return levels;
}

TEST(ImagePyramidTest, OnePassEqualsTheOriginalConstructionBitForBit) {
  cv::RNG rng(3);
  cv::Mat big(480, 640, CV_32F), odd(37, 53, CV_32F), tiny(2, 5, CV_32F), row(1, 9, CV_32F);
  for (cv::Mat* m : {&big, &odd, &tiny, &row}) rng.fill(*m, cv::RNG::UNIFORM, -50.0, 300.0);
  cv::Mat bytes(120, 97, CV_8U);
  rng.fill(bytes, cv::RNG::UNIFORM, 0, 256);
  const cv::Mat roi = big(cv::Rect(3, 5, 301, 203));  // not continuous
  int levels_compared = 0;
  for (const cv::Mat& image : {big, odd, tiny, row, bytes, roi}) {
    const ImagePyramid pyr(image, 5);
    const std::vector<PyramidLevel> ref = ReferencePyramid(image, 5);
    ASSERT_EQ(pyr.num_levels(), static_cast<int>(ref.size()));
    for (int l = 0; l < pyr.num_levels(); ++l) {
      const PyramidLevel& a = pyr.level(l);
      const PyramidLevel& b = ref[static_cast<size_t>(l)];
      ASSERT_EQ(a.width, b.width);
      ASSERT_EQ(a.height, b.height);
      ASSERT_EQ(a.data.size(), b.data.size());
      EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), sizeof(Eigen::Vector3f) * a.data.size()), 0)
          << image.cols << "x" << image.rows << " level " << l;
      EXPECT_EQ(std::memcmp(a.grad_sq.data(), b.grad_sq.data(), sizeof(float) * a.grad_sq.size()), 0)
          << image.cols << "x" << image.rows << " level " << l;
      ++levels_compared;
    }
  }
  EXPECT_EQ(levels_compared, 5 + 3 + 1 + 1 + 4 + 5);
}

TEST(PixelSelectorTest, ReachesTargetSpreadAndDeterministic) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const cv::Mat img = room.Render(cam, SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.05)),
                                           Eigen::Vector3d(0.3, 0.2, 0.5)));
  const ImagePyramid pyr(img, 5);
  PixelSelector selector;
  const std::vector<SelectedPixel> pts = selector.Select(pyr, 2000);
  EXPECT_GT(pts.size(), 0.8 * 2000);
  EXPECT_LT(pts.size(), 1.25 * 2000);
  // Spread: every cell of a 4x4 grid holds at least 2% of the points.
  int cells[4][4] = {};
  for (const SelectedPixel& p : pts) {
    EXPECT_GE(p.x, 4);
    EXPECT_LT(p.x, 752 - 4);
    ++cells[p.y * 4 / 480][p.x * 4 / 752];
  }
  for (auto& row : cells)
    for (int c : row) EXPECT_GT(c, 0.02 * pts.size());
  const std::vector<SelectedPixel> again = selector.Select(pyr, 2000);
  ASSERT_EQ(again.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) EXPECT_EQ(again[i].x, pts[i].x);
  // A smaller target gives fewer points.
  EXPECT_LT(selector.Select(pyr, 500).size(), 0.7 * pts.size());
  // Flat image: no points at all.
  EXPECT_TRUE(selector.Select(ImagePyramid(cv::Mat(480, 752, CV_32F, cv::Scalar(100)), 5)).empty());
}

// selector.warm_start (default): a keyframe's selection starts from the previous one's final
// cell side (DSO's currentPotential). On a rendered room at a keyframe's target (1500) a
// fresh selector needs the density corrections from d = 3; the next call on a neighbouring
// view needs one pass and still lands in the target band, and on the same image it selects
// exactly what the first call did (the same final d). Without warm_start every call repeats
// the corrections.
TEST(PixelSelectorTest, WarmStartBeginsAtThePreviousCellSide) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const ImagePyramid a(room.Render(cam, SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.05)), Eigen::Vector3d(0.3, 0.2, 0.5))),
                       5);
  const ImagePyramid b(
      room.Render(cam, SE3(SO3::Exp(Eigen::Vector3d(0.12, -0.18, 0.05)), Eigen::Vector3d(0.33, 0.2, 0.52))), 5);
  const int target = 1500;
  PixelSelector warm;
  ASSERT_TRUE(PixelSelectorOptions{}.warm_start);
  const std::vector<SelectedPixel> first = warm.Select(a, target);
  EXPECT_GE(warm.last_passes(), 2);
  const int d_first = warm.last_potential();
  EXPECT_GT(d_first, PixelSelectorOptions{}.initial_potential);
  const std::vector<SelectedPixel> next = warm.Select(b, target);
  EXPECT_EQ(warm.last_passes(), 1);
  EXPECT_GT(next.size(), 0.8 * target);
  EXPECT_LT(next.size(), 1.25 * target);
  const std::vector<SelectedPixel> same = warm.Select(a, target);
  EXPECT_EQ(warm.last_passes(), 1);
  EXPECT_EQ(warm.last_potential(), d_first);
  ASSERT_EQ(same.size(), first.size());
  for (size_t i = 0; i < same.size(); ++i) ASSERT_TRUE(same[i].x == first[i].x && same[i].y == first[i].y) << i;
  // A target four times smaller starts from twice the cell side (count ~ 1 / d^2): the same
  // passes, cell side and pixels as a cold selector whose initial_potential is 2 d_first.
  const std::vector<SelectedPixel> quarter = warm.Select(a, target / 4);
  PixelSelectorOptions from_double;
  from_double.warm_start = false;
  from_double.initial_potential = 2 * d_first;
  PixelSelector reference(from_double);
  const std::vector<SelectedPixel> quarter_ref = reference.Select(a, target / 4);
  EXPECT_EQ(warm.last_passes(), reference.last_passes());
  EXPECT_EQ(warm.last_potential(), reference.last_potential());
  ASSERT_EQ(quarter.size(), quarter_ref.size());
  for (size_t i = 0; i < quarter.size(); ++i) ASSERT_TRUE(quarter[i].x == quarter_ref[i].x && quarter[i].y == quarter_ref[i].y);
  PixelSelectorOptions cold_options;
  cold_options.warm_start = false;
  PixelSelector cold(cold_options);
  cold.Select(a, target);
  const int passes = cold.last_passes();
  cold.Select(b, target);
  EXPECT_GE(cold.last_passes(), 2);
  cold.Select(a, target);
  EXPECT_EQ(cold.last_passes(), passes);
}

// The candidate lists (selector.candidate_lists, default) select exactly what the original
// scan of every cell selects: same pixels, levels and gradient norms in the same order, for
// targets that need coarse-level picks (few points: large cells, empty fine cells), odd and
// even cell sides and several borders, on a rendered room and on a sparse image.
TEST(PixelSelectorTest, CandidateListsSelectWhatTheFullScanSelects) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  cv::Mat sparse(480, 752, CV_32F, cv::Scalar(100));
  for (int k = 0; k < 300; ++k) {
    const int x = 8 + (k * 37) % 730, y = 8 + (k * 53) % 460;
    sparse(cv::Rect(x, y, 3 + k % 4, 2 + k % 3)) = 100 + 20 * (k % 7);
  }
  const std::vector<ImagePyramid> pyramids = {
      ImagePyramid(room.Render(cam, SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.05)), Eigen::Vector3d(0.3, 0.2, 0.5))),
                   5),
      ImagePyramid(sparse, 5), ImagePyramid(sparse, 2)};
  int compared = 0, coarse = 0;
  for (const ImagePyramid& pyr : pyramids) {
    for (int border : {0, 4, 7}) {
      for (int target : {150, 800, 2000, 4000}) {
        // The lists' threshold test by AVX2 compares (selector.avx2_lists) and by the scalar loop.
        for (bool avx2 : {true, false}) {
          PixelSelectorOptions lists, scan;
          lists.border = scan.border = border;
          lists.avx2_lists = avx2;
          scan.candidate_lists = false;
          const std::vector<SelectedPixel> a = PixelSelector(lists).Select(pyr, target);
          const std::vector<SelectedPixel> b = PixelSelector(scan).Select(pyr, target);
          ASSERT_EQ(a.size(), b.size()) << "border " << border << " target " << target << " avx2 " << avx2;
          for (size_t i = 0; i < a.size(); ++i) {
            ASSERT_EQ(a[i].x, b[i].x) << i;
            ASSERT_EQ(a[i].y, b[i].y) << i;
            ASSERT_EQ(a[i].level, b[i].level) << i;
            ASSERT_EQ(a[i].grad_norm, b[i].grad_norm) << i;
            coarse += a[i].level > 0;
          }
          compared += static_cast<int>(a.size());
        }
      }
    }
  }
  EXPECT_GT(compared, 40000);
  EXPECT_GT(coarse, 100);  // the level-1/2 paths were compared too
}

// The thresholds' histograms row by row (selector.fast_thresholds, default; AVX2 bins where
// the CPU has them) give the original per-block loop's thresholds bit for bit: a rendered
// room, random intensities with gradients far above the last bin, odd sizes, an image
// smaller than one block, blocks of 1, 7, 32 and 100 pixels, quantiles 0, 0.5 and 1. Then a
// NaN pixel: bin 49, finite thresholds (the original indexed outside its histogram).
TEST(PixelSelectorTest, FastThresholdsEqualTheOriginalLoop) {
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  cv::RNG rng(5);
  auto noise = [&](int w, int h, double hi) {
    cv::Mat m(h, w, CV_32F);
    rng.fill(m, cv::RNG::UNIFORM, 0.0, hi);
    return m;
  };
  const std::vector<ImagePyramid> pyramids = {
      ImagePyramid(room.Render(cam, SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.05)), Eigen::Vector3d(0.3, 0.2, 0.5))),
                   5),
      ImagePyramid(noise(752, 480, 255.0), 5), ImagePyramid(noise(101, 77, 3000.0), 3),
      ImagePyramid(noise(20, 15, 255.0), 1), ImagePyramid(noise(640, 480, 40.0), 5)};
  int compared = 0, differ = 0;
  for (const ImagePyramid& pyr : pyramids) {
    for (int block : {32, 7, 1, 100}) {
      for (double quantile : {0.0, 0.5, 1.0}) {
        PixelSelectorOptions fast, original;
        fast.histogram_block = original.histogram_block = block;
        fast.gradient_quantile = original.gradient_quantile = quantile;
        original.fast_thresholds = false;
        ASSERT_TRUE(fast.fast_thresholds);  // the default
        PixelSelector a(fast), b(original);
        const std::vector<SelectedPixel> pa = a.Select(pyr, 500), pb = b.Select(pyr, 500);
        ASSERT_EQ(a.thresholds().size(), b.thresholds().size());
        for (size_t i = 0; i < a.thresholds().size(); ++i) {
          differ += std::memcmp(&a.thresholds()[i], &b.thresholds()[i], sizeof(float)) != 0;
        }
        compared += static_cast<int>(a.thresholds().size());
        ASSERT_EQ(pa.size(), pb.size());
        for (size_t i = 0; i < pa.size(); ++i) ASSERT_TRUE(pa[i].x == pb[i].x && pa[i].y == pb[i].y) << i;
      }
    }
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(compared, 20000);
  cv::Mat with_nan = noise(160, 120, 255.0);
  with_nan.at<float>(40, 50) = std::numeric_limits<float>::quiet_NaN();
  PixelSelector selector;
  selector.Select(ImagePyramid(with_nan, 3), 200);
  for (float t : selector.thresholds()) EXPECT_TRUE(std::isfinite(t));
}

// A target the image cannot give at cell side 3 and barely at side 1 (a sparse image: few
// gradient pixels) once drove the density control's "one step smaller" from side 1.43 to
// 0.43, a cell side of 0 whose loops never advanced (a field-scene replay run hung in
// MakeKeyframe). Every target must return, with at most what side 1 gives.
TEST(PixelSelectorTest, SparseImageTerminatesForEveryTarget) {
  cv::Mat img(120, 160, CV_32F, cv::Scalar(100));
  for (int k = 0; k < 60; ++k) {  // small bright squares at fixed pseudo-random places
    const int x = 8 + (k * 37) % 144, y = 8 + (k * 53) % 104;
    img(cv::Rect(x, y, 2, 2)).setTo(180);
  }
  const ImagePyramid pyr(img, 3);
  PixelSelector selector;
  size_t most = 0;
  for (int target = 20; target <= 3000; target += 20) most = std::max(most, selector.Select(pyr, target).size());
  EXPECT_GT(most, 0u);
}

TEST(PhotometricCalibrationTest, IdentityFileAndErrors) {
  const PhotometricCalibration identity;
  cv::Mat img(4, 5, CV_8U, cv::Scalar(77));
  EXPECT_FLOAT_EQ(identity.Apply(img).at<float>(2, 3), 77.0f);

  const testing::TempDir temp;  // unique per test and process (ctest -j)
  const std::filesystem::path dir = temp.Path();
  {  // gamma-like inverse response, and a vignette darker on the left.
    std::ofstream f(dir / "pcalib.txt");
    for (int i = 0; i < 256; ++i) f << 255.0 * std::pow(i / 255.0, 2.0) << " ";
    cv::Mat v(4, 5, CV_16U);
    for (int x = 0; x < 5; ++x) v.col(x).setTo(10000 * (x + 1));
    cv::imwrite((dir / "vignette.png").string(), v);
  }
  const PhotometricCalibration calib =
      PhotometricCalibration::Load((dir / "pcalib.txt").string(), (dir / "vignette.png").string());
  EXPECT_TRUE(calib.has_response());
  EXPECT_TRUE(calib.has_vignette());
  const cv::Mat out = calib.Apply(img);
  const float g = static_cast<float>(255.0 * std::pow(77 / 255.0, 2.0));
  EXPECT_NEAR(out.at<float>(0, 4), g, 1e-3);
  EXPECT_NEAR(out.at<float>(0, 0), g * 5.0f, 1e-2);
  EXPECT_THROW(calib.Apply(cv::Mat(3, 3, CV_8U, cv::Scalar(1))), std::invalid_argument);
  {
    std::ofstream f(dir / "bad.txt");
    f << "0 1 2 x";
  }
  try {
    PhotometricCalibration::Load((dir / "bad.txt").string(), "");
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PhotometricCalibration::Load((dir / "missing.txt").string(), ""), std::runtime_error);
  std::filesystem::remove_all(dir);
}

// Found by reading the pcalib loader for the fuzz targets (issue 17): std::stod accepted
// "inf", and an infinite (or overflowing) last value rescaled every entry to 0 or NaN with
// no error. Now a non-finite value or range is an error naming the file.
TEST(PhotometricCalibrationTest, NonFiniteResponseIsAnError) {
  auto response = [](const std::string& last, double first = 0.0) {
    std::ostringstream text;
    text << first << " ";
    for (int i = 1; i < 255; ++i) text << i << " ";
    text << last << "\n";
    return text.str();
  };
  std::istringstream good(response("255"));
  EXPECT_NEAR(PhotometricCalibration::LoadResponse(good, "pcalib.txt").inverse_response()[128], 128.0, 1e-4);
  for (const std::string& text : {response("inf"), response("nan"), response("1e308", -1e308)}) {
    std::istringstream in(text);
    try {
      PhotometricCalibration::LoadResponse(in, "pcalib.txt");
      FAIL() << "accepted a non-finite response";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("pcalib.txt: ", 0), 0u) << e.what();
    }
  }
}

TEST(PhotometricCalibrationTest, SharedLinearResponseIsIdentity) {
  DVIO_REQUIRE_DATA(path, "euroc/calibration/pcalib_linear_8bit.txt");
  const PhotometricCalibration calib = PhotometricCalibration::Load(path, "");
  for (int i = 0; i < 256; ++i) EXPECT_NEAR(calib.inverse_response()[i], i, 1e-4);
}

TEST(UndistorterTest, CroppedEurocTargetRecoversTheScene) {
  const PinholeRadtanCamera src(752, 480, 458.654, 457.296, 367.215, 248.375, -0.28340811,
                                0.07395907, 0.00019359, 1.76187114e-05);
  const PinholeCamera target = MakeCroppedPinhole(src, 640, 480);
  const Undistorter undistorter(src, target);
  EXPECT_DOUBLE_EQ(undistorter.valid_fraction(), 1.0);
  EXPECT_GT(target.fx(), 300.0);
  EXPECT_LT(target.fx(), 460.0);
  // The same room seen through the distorted camera and through the ideal target.
  const testing::TestRoom room(5, 0.3);
  const SE3 T_w_c(SO3(), Eigen::Vector3d(0.2, 0.1, 0.0));
  const cv::Mat distorted = room.Render(src, T_w_c);
  const cv::Mat ideal = room.Render(target, T_w_c);
  const cv::Mat undistorted = undistorter.Undistort(distorted);
  ASSERT_EQ(undistorted.size(), ideal.size());
  double sum_abs = 0.0;
  for (int y = 0; y < ideal.rows; ++y)
    for (int x = 0; x < ideal.cols; ++x) sum_abs += std::abs(undistorted.at<float>(y, x) - ideal.at<float>(y, x));
  EXPECT_LT(sum_abs / ideal.total(), 1.0);  // intensity units (bilinear resampling error)
  // A wrong map (no distortion) is clearly worse: the test can fail.
  const Undistorter wrong(PinholeCamera(752, 480, 458.654, 457.296, 367.215, 248.375), target);
  const cv::Mat bad = wrong.Undistort(distorted);
  double sum_bad = 0.0;
  for (int y = 0; y < ideal.rows; ++y)
    for (int x = 0; x < ideal.cols; ++x) sum_bad += std::abs(bad.at<float>(y, x) - ideal.at<float>(y, x));
  EXPECT_GT(sum_bad / ideal.total(), 5.0);
}

}  // namespace
}  // namespace dvio
