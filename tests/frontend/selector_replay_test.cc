// Diagnosis (disabled): the pixel selector on one EuRoC-replay image, preprocessed as `dvio
// run` does (EuRoC cam0 -> 640x480 pinhole, vignette). DVIO_SEL_IMAGE=<png>
// [DVIO_SEL_VIGNETTE=<vignette.png>].
#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "dvio/camera/reference_cameras.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/pixel_selector.h"

namespace dvio {
namespace {

TEST(PixelSelectorReplay, DISABLED_OneImage) {
  const char* path = std::getenv("DVIO_SEL_IMAGE");
  if (!path) GTEST_SKIP() << "set DVIO_SEL_IMAGE";
  const auto cam = MakeEuRoCCam0();
  const char* vig = std::getenv("DVIO_SEL_VIGNETTE");
  const ImagePreprocessor pre(*cam, 640, 480, vig ? PhotometricCalibration::Load("", vig) : PhotometricCalibration());
  const cv::Mat raw = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(raw.empty());
  const ImagePyramid pyr(pre.Process(raw), 5);
  PixelSelector sel;
  const auto pts = sel.Select(pyr, 1500);
  std::printf("selected %zu\n", pts.size());
}

}  // namespace
}  // namespace dvio
