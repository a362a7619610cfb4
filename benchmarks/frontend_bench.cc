// Frontend micro-benchmarks at EuRoC resolution (752 x 480 pinhole) on frames of the
// synthetic room (synth/): pyramid construction (the baseline the others are read
// against), DSO pixel selection, coarse-to-fine tracking of one frame (PAPER.md eq. 12-13)
// one depth-filter trace of 1500 immature points (eq. 16-17), and one windowed photometric
// BA of 6 keyframes with ~2000 active points (what every new keyframe costs).
//   build-*/bin/frontend_bench
// Read the ratios Track / Pyramid etc. from the same run; absolute times depend on the
// machine.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "dvio/camera/reference_cameras.h"
#include "dvio/frontend/coarse_tracker.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/immature_point.h"
#include "dvio/frontend/monocular_initializer.h"
#include "dvio/frontend/photometric_ba.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/io/png_decoder.h"
#include "dvio/synth/renderer.h"

// Heap allocations, counted by the replaced global operator new (the "allocs" counters:
// allocations per benchmark iteration; the hot paths should make none per frame).
namespace {
std::atomic<long> g_num_allocations{0};
}  // namespace

// GCC warns that free() does not match the operator new it inlined; here both are ours.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_num_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace dvio {
namespace {

long Allocations() { return g_num_allocations.load(std::memory_order_relaxed); }
// state.range(0) of the before/after pairs: 0 = simd off (the original code), 1 = auto.
SimdMode ModeArg(const benchmark::State& state) { return state.range(0) == 0 ? SimdMode::kOff : SimdMode::kAuto; }
// The tracker of the before/after pairs: 0 = the original (simd off, no relative-decrease
// stop), 1 = the batched kernel only, 2 = batched + the relative-decrease stop (the defaults
// before max_consecutive_rejections), 3 = the defaults (+ the rejected-steps stop).
CoarseTrackerOptions TrackerArg(const benchmark::State& state) {
  CoarseTrackerOptions o;
  o.simd = ModeArg(state);
  if (state.range(0) < 2) o.min_relative_decrease = -1;
  if (state.range(0) < 3) o.max_consecutive_rejections = 0;
  return o;
}

struct Fixture {
  PinholeCamera camera{752, 480, 458.654, 457.296, 367.215, 248.375};
  ImagePyramid ref, cur;
  std::vector<ReferencePoint> points;
  cv::Mat ref_image;
  SE3 T_cur_ref;

  Fixture() {
    auto scene = std::make_shared<synth::Scene>(synth::MakeScene({}));
    synth::RenderOptions ro;
    ro.num_threads = 1;
    synth::Renderer renderer(camera, scene, ro);
    Eigen::Matrix3d R_w_c;  // camera looks along world +x, image y down = world -z
    R_w_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const SE3 T_w_ref(SO3::FromMatrix(R_w_c), Eigen::Vector3d(0.5, 0.5, 1.3));
    const SE3 T_w_cur = T_w_ref * SE3(SO3::Exp(Eigen::Vector3d(0.005, 0.01, 0.0)), Eigen::Vector3d(0.02, 0.0, 0.01));
    synth::FrameSettings fs;
    const synth::RenderedFrame a = renderer.Render(T_w_ref, fs);
    fs.want_depth = false;
    const synth::RenderedFrame b = renderer.Render(T_w_cur, fs);
    ref_image = a.image;
    ref = ImagePyramid(a.image, 5);
    cur = ImagePyramid(b.image, 5);
    for (const SelectedPixel& p : PixelSelector().Select(ref, 2000)) {
      const float z = a.depth.at<float>(p.y, p.x);
      if (z > 0) points.push_back({Eigen::Vector2d(p.x, p.y), 1.0 / z, 1.0});
    }
    T_cur_ref = T_w_cur.inverse() * T_w_ref;
  }
};

const Fixture& F() {
  static const Fixture f;
  return f;
}

void BM_Pyramid(benchmark::State& state) {
  const Fixture& f = F();
  for (auto _ : state) benchmark::DoNotOptimize(ImagePyramid(f.ref_image, 5));
}
BENCHMARK(BM_Pyramid)->Unit(benchmark::kMillisecond);

// Arg 0: selector.warm_start false (every call's density control from initial_potential,
// the original), 1: the default (from the previous call's final cell side; after the first
// iteration that is the steady state of a keyframe sequence). Counter passes: selection
// passes of the last call.
void BM_PixelSelection(benchmark::State& state) {
  const Fixture& f = F();
  PixelSelectorOptions options;
  options.warm_start = state.range(0) != 0;
  PixelSelector selector(options);
  for (auto _ : state) benchmark::DoNotOptimize(selector.Select(f.ref, 2000));
  state.counters["passes"] = selector.last_passes();
}
BENCHMARK(BM_PixelSelection)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Arg: TrackerArg (0 the original, 1 batched kernel, 2 the defaults). From the identity (the default
// start of the old benchmark) and from a start 1 mm / 0.06 deg off the truth (what a
// constant-velocity or IMU prediction gives).
void TrackFrame(benchmark::State& state, const SE3& start) {
  const Fixture& f = F();
  CoarseTracker tracker(TrackerArg(state));
  tracker.SetReference(f.ref, f.camera, f.points);
  TrackingResult r;
  long allocs = 0;
  for (auto _ : state) {
    const long a0 = Allocations();
    r = tracker.Track(f.cur, start);
    allocs = Allocations() - a0;
    benchmark::DoNotOptimize(r);
  }
  const SE3 d = r.T_cur_ref.inverse() * f.T_cur_ref;
  state.counters["points"] = static_cast<double>(f.points.size());
  state.counters["err_mm"] = 1e3 * d.translation().norm();
  state.counters["iterations"] = r.iterations;
  state.counters["allocs"] = static_cast<double>(allocs);
}
void BM_TrackFrame(benchmark::State& state) { TrackFrame(state, SE3()); }
BENCHMARK(BM_TrackFrame)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);
void BM_TrackFramePredicted(benchmark::State& state) {
  TrackFrame(state, SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.001, 0.0)), Eigen::Vector3d(0.001, 0.0, 0.0)) * F().T_cur_ref);
}
BENCHMARK(BM_TrackFramePredicted)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

// Reading a frame: the rendered reference as an 8-bit PNG the way dvio synth writes it
// (cv::imwrite defaults), decoded from memory. Arg 0: cv::imdecode (libpng + zlib, what
// cv::imread does), 1: io/png_decoder.h's fast path (same pixels).
void BM_DecodePng(benchmark::State& state) {
  const Fixture& f = F();
  cv::Mat image8;
  f.ref_image.convertTo(image8, CV_8U);
  std::vector<uint8_t> png;
  cv::imencode(".png", image8, png);
  PngGreyDecoder decoder;
  cv::Mat out;
  for (auto _ : state) {
    if (state.range(0) == 0) {
      out = cv::imdecode(png, cv::IMREAD_UNCHANGED);
    } else if (!decoder.Decode(png.data(), png.size(), &out)) {
      state.SkipWithError("fast path refused the file");
      break;
    }
    benchmark::DoNotOptimize(out.data);
  }
  state.counters["max_abs_diff"] = cv::norm(out, image8, cv::NORM_INF);
}
BENCHMARK(BM_DecodePng)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Photometric correction + undistortion of one 752x480 EuRoC cam0 (radtan) frame to the
// 640x480 pinhole, with a vignette as dvio synth writes one. Arg 0: preprocess.kernel opencv
// (the default: Apply + UndistortTables), 1: fused, 2: opencv with remap_tables false (Apply +
// cv::remap, the original; the same bits as 0).
void BM_Preprocess(benchmark::State& state) {
  const Fixture& f = F();
  cv::Mat raw;
  f.ref_image.convertTo(raw, CV_8U);
  const std::string vignette = (std::filesystem::temp_directory_path() / "dvio_frontend_bench_vignette.png").string();
  cv::Mat v(raw.rows, raw.cols, CV_16U);
  for (int y = 0; y < v.rows; ++y) {
    for (int x = 0; x < v.cols; ++x) {
      const double r2 = ((x - 376.0) * (x - 376.0) + (y - 240.0) * (y - 240.0)) / (450.0 * 450.0);
      v.at<uint16_t>(y, x) = static_cast<uint16_t>(65535.0 / ((1.0 + 0.3 * r2) * (1.0 + 0.3 * r2)));
    }
  }
  cv::imwrite(vignette, v);
  const PhotometricCalibration calib = PhotometricCalibration::Load("", vignette);
  std::filesystem::remove(vignette);
  ImagePreprocessorOptions options;
  options.kernel = state.range(0) == 1 ? PreprocessKernel::kFused : PreprocessKernel::kOpenCv;
  options.remap_tables = state.range(0) != 2;
  const ImagePreprocessor pre(*MakeEuRoCCam0(), 640, 480, calib, options);
  for (auto _ : state) benchmark::DoNotOptimize(pre.Process(raw));
}
BENCHMARK(BM_Preprocess)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// One Linearize of level 0 (the tracker's inner loop alone) at the true pose.
void BM_TrackerLinearizeL0(benchmark::State& state) {
  const Fixture& f = F();
  CoarseTrackerOptions options;
  options.simd = ModeArg(state);
  CoarseTracker tracker(options);
  tracker.SetReference(f.ref, f.camera, f.points);
  Eigen::Matrix<double, 8, 8> H;
  Eigen::Matrix<double, 8, 1> g;
  int n = 0, n_out = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tracker.Linearize(f.cur, 0, f.T_cur_ref, {}, options.outlier_cutoff, &H, &g, &n, &n_out));
  }
  state.counters["residuals"] = n;
  state.counters["ns_per_point"] =
      benchmark::Counter(static_cast<double>(n / kPatternSize), benchmark::Counter::kIsIterationInvariantRate |
                                                                    benchmark::Counter::kInvert);
}
BENCHMARK(BM_TrackerLinearizeL0)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The monocular initializer's alignment of its second frame (the tracking pair: 2 cm,
// 0.6 deg; rotation-only so far, no snap): coarse-to-fine LM over 8 + ~1500 unknowns.
// Arg 0: initializer.cached_evaluate false (the original Evaluate), 1: the default (same bits),
// 2: cached_evaluate with avx2_accumulate false (the scalar residual loop and 2-double
// columns; same bits).
void BM_InitializerAddFrame(benchmark::State& state) {
  const Fixture& f = F();
  MonocularInitializerOptions options;
  options.cached_evaluate = state.range(0) != 0;
  options.avx2_accumulate = state.range(0) != 2;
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
  state.counters["snapped"] = init.snapped();
  state.counters["rmse"] = init.last_rmse();
  state.counters["t_x1e3"] = 1e3 * init.T_cur_first().translation().x();
}
BENCHMARK(BM_InitializerAddFrame)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_TraceImmature1500(benchmark::State& state) {
  const Fixture& f = F();
  std::vector<ImmaturePoint> base;
  for (const ReferencePoint& p : f.points) {
    if (base.size() >= 1500) break;
    if (p.pixel.x() > 4 && p.pixel.y() > 4 && p.pixel.x() < 747 && p.pixel.y() < 475) base.emplace_back(f.ref.level(0), p.pixel);
  }
  ImmaturePointOptions options;
  options.simd = ModeArg(state);
  long allocs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<ImmaturePoint> pts = base;
    state.ResumeTiming();
    const long a0 = Allocations();
    const ImmatureTraceGeometry geometry(f.camera, f.T_cur_ref, {});
    for (ImmaturePoint& p : pts) p.TraceOn(f.cur.level(0), geometry, options);
    allocs = Allocations() - a0;
    benchmark::DoNotOptimize(pts);
  }
  state.counters["allocs"] = static_cast<double>(allocs);
}
// Arg 0: immature.simd off (the original search loop), 1: auto.
BENCHMARK(BM_TraceImmature1500)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Six keyframes 3 cm apart (rendered), 400 points on each of the five oldest with true
// inverse depths 3% off and the free keyframes 3 mm / 0.1 deg off: one BA call with the
// default options (as after a new keyframe).
struct BaFixture {
  PinholeCamera camera{752, 480, 458.654, 457.296, 367.215, 248.375};
  std::vector<ImagePyramid> pyramids;
  std::vector<PhotometricBAKeyframe> keyframes;
  std::vector<PhotometricBAPoint> points;

  BaFixture() {
    auto scene = std::make_shared<synth::Scene>(synth::MakeScene({}));
    synth::RenderOptions ro;
    ro.num_threads = 1;
    synth::Renderer renderer(camera, scene, ro);
    Eigen::Matrix3d R_w_c;
    R_w_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const SE3 T_w_0(SO3::FromMatrix(R_w_c), Eigen::Vector3d(0.5, 0.5, 1.3));
    std::vector<synth::RenderedFrame> frames;
    for (int k = 0; k < 6; ++k) {
      const SE3 T = T_w_0 * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.004 * k, 0.0)), Eigen::Vector3d(0.03 * k, 0.0, 0.005 * k));
      synth::FrameSettings fs;
      frames.push_back(renderer.Render(T, fs));
      pyramids.emplace_back(frames.back().image, 1);
      const SE3 off = k == 0 ? SE3() : SE3(SO3::Exp(Eigen::Vector3d(0.001, -0.001, 0.0015)), Eigen::Vector3d(0.002, -0.002, 0.001));
      PhotometricBAKeyframe kf;
      kf.T_w_c = T * off;
      keyframes.push_back(kf);
    }
    for (int k = 0; k < 6; ++k) keyframes[k].image = &pyramids[k].level(0);
    for (int k = 0; k < 5; ++k) {
      int n = 0;
      for (const SelectedPixel& p : PixelSelector().Select(pyramids[k], 600)) {
        const float z = frames[k].depth.at<float>(p.y, p.x);
        if (z <= 0 || p.x < 8 || p.y < 8 || p.x >= 744 || p.y >= 472 || n >= 400) continue;
        PhotometricBAPoint b;
        b.host = k;
        b.pixel = Eigen::Vector2d(p.x, p.y);
        b.idepth = (1.0 + 0.03 * ((n % 5) - 2) / 2.0) / z;
        points.push_back(b);
        ++n;
      }
    }
  }
};

// Arg 0: ba.simd off, no prefetch, no fused candidates (the original), 1: simd auto, 2: simd
// auto and prefetch (the previous defaults), 3: the defaults (2 + fused_candidates).
void BM_WindowBA(benchmark::State& state) {
  static const BaFixture f;
  PhotometricBAOptions opt;
  opt.simd = state.range(0) == 0 ? SimdMode::kOff : SimdMode::kAuto;
  opt.prefetch = state.range(0) >= 2;
  opt.fused_candidates = state.range(0) == 3;
  PhotometricBASummary s;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<PhotometricBAKeyframe> k = f.keyframes;
    std::vector<PhotometricBAPoint> p = f.points;
    state.ResumeTiming();
    s = RunPhotometricBA(f.camera, opt, &k, &p);
    benchmark::DoNotOptimize(p);
  }
  state.counters["points"] = static_cast<double>(f.points.size());
  state.counters["pairs"] = s.num_pairs;
  state.counters["iterations"] = s.iterations;
  state.counters["energy_ratio"] = s.final_energy / std::max(1e-12, s.initial_energy);
}
BENCHMARK(BM_WindowBA)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

// The same BA with the old gauge (oldest keyframe fixed, no gauge projection).
void BM_WindowBAFixedGauge(benchmark::State& state) {
  static const BaFixture f;
  PhotometricBAOptions opt;
  opt.marginalize = false;
  PhotometricBASummary s;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<PhotometricBAKeyframe> k = f.keyframes;
    std::vector<PhotometricBAPoint> p = f.points;
    state.ResumeTiming();
    s = RunPhotometricBA(f.camera, opt, &k, &p);
    benchmark::DoNotOptimize(p);
  }
  state.counters["iterations"] = s.iterations;
  state.counters["energy_ratio"] = s.final_energy / std::max(1e-12, s.initial_energy);
}
BENCHMARK(BM_WindowBAFixedGauge)->Unit(benchmark::kMillisecond);

// What a keyframe costs with marginalization: the oldest keyframe (400 points) leaves
// (MarginalizePhotometricKeyframe), then the BA of the remaining five with the new prior
// and first-estimate Jacobians.
// Arg 0: ba.tiled_schur off (Eigen's rank update per point), 1: the defaults.
void BM_MarginalizeAndWindowBA(benchmark::State& state) {
  static const BaFixture f;
  PhotometricBAOptions opt;
  opt.tiled_schur = state.range(0) == 1;
  PhotometricBASummary s;
  double rank = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<PhotometricBAKeyframe> k = f.keyframes;
    for (size_t i = 0; i < k.size(); ++i) k[i].id = static_cast<int>(i);
    std::vector<PhotometricBAPoint> p = f.points;
    state.ResumeTiming();
    const PhotometricMarginalization m = MarginalizePhotometricKeyframe(f.camera, opt, 0, &k, p, {}, nullptr);
    std::vector<PhotometricBAPoint> kept;
    for (size_t i = 0; i < p.size(); ++i) {
      if (m.fate[i] != PointFate::kKept) continue;
      kept.push_back(p[i]);
      --kept.back().host;
    }
    k.erase(k.begin());
    s = RunPhotometricBA(f.camera, opt, &k, &kept, m.prior.get());
    rank = m.prior_rank;
    benchmark::DoNotOptimize(kept);
  }
  state.counters["prior_rank"] = rank;
  state.counters["iterations"] = s.iterations;
  state.counters["energy_ratio"] = s.final_energy / std::max(1e-12, s.initial_energy);
}
BENCHMARK(BM_MarginalizeAndWindowBA)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace dvio

BENCHMARK_MAIN();
