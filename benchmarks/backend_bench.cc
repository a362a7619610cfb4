// Microseconds per backend window update (SlidingWindowBackend::AddFrame: IMU
// preintegration, Gauss-Newton, marginalization) against the window size, on the synthetic
// scenario of backend/replay.h at 20 Hz with simulated relative poses (1 cm, 0.5 deg).
// Target (issue 6): <= 300 us per frame for the paper's window (num_recent_frames = 2).
// Also the pose-only window (--no-imu) as the baseline in the same run, and the paper's
// window without first-estimate Jacobians (BackendOptions::first_estimate_jacobians).
//   build-*/bin/backend_bench [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <random>

#include "dvio/backend/replay.h"

namespace dvio {
namespace {

struct Frames {
  SyntheticScenario sc;
  std::vector<size_t> index;  // gt indices of frames (20 Hz)
};

const Frames& GetFrames() {
  static const Frames frames = [] {
    Frames f;
    f.sc = MakeSyntheticScenario(60.0, ImuParams(), 1);
    for (size_t i = 0; i < f.sc.gt.states.size(); i += 10) f.index.push_back(i);
    return f;
  }();
  return frames;
}

void BM_WindowUpdate(benchmark::State& state, bool use_imu, bool fej = true) {
  const Frames& f = GetFrames();
  const auto& g = f.sc.gt.states;
  BackendOptions bo;
  bo.num_recent_frames = static_cast<int>(state.range(0));
  bo.use_imu = use_imu;
  bo.first_estimate_jacobians = fej;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  std::unique_ptr<SlidingWindowBackend> backend;
  size_t next = 0;
  double iterations = 0, warnings = 0, updates = 0;
  auto reset = [&] {
    backend = std::make_unique<SlidingWindowBackend>(bo, [](const std::string&) {});
    backend->Initialize(g[0].t_ns, g[0].T_w_b, *g[0].v_w_b, ImuBias());
    next = 1;
  };
  reset();
  Matrix6d info = Matrix6d::Zero();
  const double sr = 0.5 * 3.14159265358979 / 180.0, st = 0.01;
  info.diagonal() << Eigen::Vector3d::Constant(1 / (sr * sr)),
      Eigen::Vector3d::Constant(1 / (st * st));
  for (auto _ : state) {
    if (next >= f.index.size()) {
      state.PauseTiming();
      reset();
      state.ResumeTiming();
    }
    const auto& cur = g[f.index[next]];
    RelativePoseMeasurement m;
    m.ref_frame_id = backend->reference_keyframe_id();
    Eigen::Matrix<double, 6, 1> d;
    for (int k = 0; k < 6; ++k) d(k) = n01(rng) * (k < 3 ? sr : st);
    m.T_ref_cur = (g[f.index[m.ref_frame_id]].T_w_b.inverse() * cur.T_w_b).Retract(d);
    m.information = info;
    UpdateReport report;
    backend->AddFrame(cur.t_ns, f.sc.imu, m, &report);
    iterations += report.iterations;
    warnings += static_cast<double>(report.warnings.size());
    ++updates;
    ++next;
  }
  state.counters["gn_iterations"] = iterations / std::max(1.0, updates);
  state.counters["warnings"] = warnings;
  state.counters["states"] = bo.num_recent_frames + 1;
  state.counters["unknowns"] = (bo.num_recent_frames + 1) * (use_imu ? 15 : 6);
}

void BM_WindowUpdateImu(benchmark::State& state) { BM_WindowUpdate(state, true); }
void BM_WindowUpdatePoseOnly(benchmark::State& state) { BM_WindowUpdate(state, false); }
// Ablation: only the marginal prior first-estimate (the cost of FEJ is the difference).
void BM_WindowUpdateImuNoFej(benchmark::State& state) { BM_WindowUpdate(state, true, false); }

BENCHMARK(BM_WindowUpdateImu)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WindowUpdatePoseOnly)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WindowUpdateImuNoFej)->Arg(2)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace dvio

BENCHMARK_MAIN();
