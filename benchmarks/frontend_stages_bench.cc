// Before/after pairs of the per-frame stages outside the tracker and the BA (issue 14):
// preprocessing's vignette division, pixel selection's thresholds, the monocular
// initializer's accumulation. Frames of the synthetic room
// (synth/) at EuRoC resolution, as frontend_bench.cc. Arg 0 = the previous path (the option
// off), 1 = the default; both give the same bits (tests).
//   build-*/bin/frontend_stages_bench
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dvio/camera/reference_cameras.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/monocular_initializer.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/synth/renderer.h"

namespace dvio {
namespace {

struct Frames {
  PinholeCamera camera{752, 480, 458.654, 457.296, 367.215, 248.375};
  cv::Mat ref_image;
  ImagePyramid ref, cur;

  Frames() {
    auto scene = std::make_shared<synth::Scene>(synth::MakeScene({}));
    synth::RenderOptions ro;
    ro.num_threads = 1;
    synth::Renderer renderer(camera, scene, ro);
    Eigen::Matrix3d R_w_c;  // camera looks along world +x, image y down = world -z
    R_w_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const SE3 T_w_ref(SO3::FromMatrix(R_w_c), Eigen::Vector3d(0.5, 0.5, 1.3));
    const SE3 T_w_cur = T_w_ref * SE3(SO3::Exp(Eigen::Vector3d(0.005, 0.01, 0.0)), Eigen::Vector3d(0.02, 0.0, 0.01));
    synth::FrameSettings fs;
    fs.want_depth = false;
    const synth::RenderedFrame a = renderer.Render(T_w_ref, fs);
    const synth::RenderedFrame b = renderer.Render(T_w_cur, fs);
    ref_image = a.image;
    ref = ImagePyramid(a.image, 5);
    cur = ImagePyramid(b.image, 5);
  }
};

const Frames& F() {
  static const Frames f;
  return f;
}

// Photometric correction + undistortion of one 752x480 EuRoC cam0 frame to the 640x480
// pinhole with a vignette (as frontend_bench's BM_Preprocess/0, the EuRoC-replay case): Arg 0 =
// the vignette division by SSE, 1 = preprocess.avx2_vignette (the default).
void BM_PreprocessVignette(benchmark::State& state) {
  cv::Mat raw;
  F().ref_image.convertTo(raw, CV_8U);
  const std::string path = (std::filesystem::temp_directory_path() / "dvio_stages_bench_vignette.png").string();
  cv::Mat v(raw.rows, raw.cols, CV_16U);
  for (int y = 0; y < v.rows; ++y) {
    for (int x = 0; x < v.cols; ++x) {
      const double r2 = ((x - 376.0) * (x - 376.0) + (y - 240.0) * (y - 240.0)) / (450.0 * 450.0);
      v.at<uint16_t>(y, x) = static_cast<uint16_t>(65535.0 / ((1.0 + 0.3 * r2) * (1.0 + 0.3 * r2)));
    }
  }
  cv::imwrite(path, v);
  const PhotometricCalibration calib = PhotometricCalibration::Load("", path);
  std::filesystem::remove(path);
  ImagePreprocessorOptions options;
  options.avx2_vignette = state.range(0) != 0;
  const ImagePreprocessor pre(*MakeEuRoCCam0(), 640, 480, calib, options);
  for (auto _ : state) benchmark::DoNotOptimize(pre.Process(raw));
}
BENCHMARK(BM_PreprocessVignette)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// A whole Select of 2000 points: Arg 0 = the original threshold loop, 1 =
// selector.fast_thresholds (the default).
void BM_PixelSelectionThresholds(benchmark::State& state) {
  PixelSelectorOptions options;
  options.fast_thresholds = state.range(0) != 0;
  const PixelSelector selector(options);
  for (auto _ : state) benchmark::DoNotOptimize(selector.Select(F().ref, 2000));
}
BENCHMARK(BM_PixelSelectionThresholds)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The initializer's alignment of its second frame (as frontend_bench's BM_InitializerAddFrame):
// Arg 0 = cached_evaluate with 2-double columns, 1 = initializer.avx2_accumulate (the default).
void BM_InitializerAccumulate(benchmark::State& state) {
  const Frames& f = F();
  MonocularInitializerOptions options;
  options.avx2_accumulate = state.range(0) != 0;
  MonocularInitializer base(options);
  base.SetFirstFrame(f.ref, f.camera);
  MonocularInitializer init = base;
  for (auto _ : state) {
    state.PauseTiming();
    init = base;
    state.ResumeTiming();
    init.AddFrame(f.cur);
    benchmark::DoNotOptimize(init);
  }
  state.counters["rmse"] = init.last_rmse();
}
BENCHMARK(BM_InitializerAccumulate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dvio

BENCHMARK_MAIN();
