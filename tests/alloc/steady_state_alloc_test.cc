// Steady-state heap allocations (issue 14: "no per-frame heap allocation in the hot path").
//
// This test binary, and only it, replaces malloc / calloc / realloc / memalign with
// forwarders to glibc's own (__libc_malloc, ...) that count calls while a scope is
// open: the libraries are built and linked unchanged, every allocation is seen (operator
// new, Eigen's aligned_malloc, std::string), and the counter lives in this file alone.
// Without glibc the tests are skipped.
//
// Checked: the engine's per-iteration work allocates nothing once its buffers exist (a
// factor's cost and linearization, first-estimate and marginal-prior factors, the dense
// linearization with its scratch, the trust-region core with its workspace), and the
// backend window's update stays within a bound per frame in steady state (what is left: the
// new frame's factors, its variables and the new marginal prior, not the solve); the
// frontend's per-frame work allocates nothing on a repeat frame: a pyramid rebuilt into kept
// storage, the coarse image of the frozen-frame check, tracking against a reference with
// the caller's workspace.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "dvio/backend/replay.h"
#include "dvio/backend/sliding_window.h"
#include "dvio/factors/between_factor.h"
#include "dvio/factors/marginal_prior_factor.h"
#include "dvio/graph/first_estimate_factor.h"
#include "dvio/graph/key.h"
#include "dvio/solvers/marginalizer.h"
#include "dvio/frontend/coarse_tracker.h"
#include "dvio/frontend/image_pyramid.h"
#include "dvio/frontend/pixel_selector.h"
#include "dvio/solvers/trust_region.h"
#include "tests/frontend/test_scene.h"

#if defined(__GLIBC__)
#define DVIO_COUNTING_MALLOC 1
namespace {
// Test-only state of the replaced allocator (this binary only).
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
inline void Count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* __libc_malloc(size_t size) noexcept;
void* __libc_calloc(size_t count, size_t size) noexcept;
void* __libc_realloc(void* p, size_t size) noexcept;
void* __libc_memalign(size_t alignment, size_t size) noexcept;
void __libc_free(void* p) noexcept;

void* malloc(size_t size) noexcept {
  Count();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) noexcept {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, size_t size) noexcept {
  Count();
  return __libc_realloc(p, size);
}
void* memalign(size_t alignment, size_t size) noexcept {
  Count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) noexcept {
  Count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) noexcept {
  Count();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* p) noexcept { __libc_free(p); }
}
#else
#define DVIO_COUNTING_MALLOC 0
#endif

namespace dvio {
namespace {

// Steady-state allocation calls per frame of the window update below, at most: 128 measured
// (the new frame's IMU, bias and relative-pose factors with their noise models and
// first-estimate wrappers, its three variables, the new marginal prior and its Schur
// complement), plus a margin for another standard library. The solve itself allocates
// nothing (a dense system, its factorization or a copy of the estimate per iteration, as
// before this bound, is ~10 allocations each time: several hundred per frame).
constexpr double kBackendAllocationsPerFrameBound = 160.0;

// Allocation calls made by `body`.
template <typename F>
long AllocationsOf(F&& body) {
#if DVIO_COUNTING_MALLOC
  allocations.store(0);
  counting.store(true);
  body();
  counting.store(false);
  return allocations.load();
#else
  body();
  return -1;
#endif
}

#define SKIP_WITHOUT_COUNTING() \
  if (!DVIO_COUNTING_MALLOC) GTEST_SKIP() << "allocation counting needs glibc"

// The counter itself: a heap allocation in the scope is seen, one outside is not.
TEST(SteadyStateAllocTest, CounterSeesAllocations) {
  SKIP_WITHOUT_COUNTING();
  std::unique_ptr<std::vector<double>> keep;
  EXPECT_EQ(AllocationsOf([&] { keep = std::make_unique<std::vector<double>>(100); }), 2);
  EXPECT_EQ(AllocationsOf([&] { Eigen::VectorXd v(50); v.setZero(); keep->push_back(v.sum()); }), 2);
  EXPECT_EQ(AllocationsOf([] {}), 0);
}

Values TwoPoses() {
  Values v;
  v.Insert(X(0), SE3(SO3::Exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 2, 3)));
  v.Insert(X(1), SE3(SO3::Exp(Eigen::Vector3d(0.2, 0.1, -0.1)), Eigen::Vector3d(1.5, 2, 2.5)));
  v.Insert(V(1), Eigen::Vector3d(0.3, -0.1, 0.2));
  return v;
}

// Cost and linearization of the factors the window evaluates every iteration: a sized
// factor (full noise model, Huber), its first-estimate wrapper with a mixed point, and a
// marginal prior.
TEST(SteadyStateAllocTest, FactorEvaluationAllocatesNothing) {
  SKIP_WITHOUT_COUNTING();
  const Values values = TwoPoses();
  Matrix6d information = Matrix6d::Identity() * 100.0;
  information(0, 1) = information(1, 0) = 20.0;
  auto between = std::make_shared<BetweenFactor<SE3>>(
      X(0), X(1), values.at<SE3>(X(0)).inverse() * values.at<SE3>(X(1)),
      NoiseModel::FromInformation(information), MakeRobustKernel("huber", 1.0));
  Values first;
  first.Insert(X(0), values.at<SE3>(X(0)).Retract(SE3::Tangent::Constant(0.01)));
  const std::shared_ptr<const Factor> fej = WithFirstEstimates(between, first);
  ASSERT_NE(fej, between);
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(9, 9) * 4.0;
  H(0, 8) = H(8, 0) = 1.0;
  const auto prior = MarginalPriorFactor::FromHessian({X(1), V(1)}, values, H,
                                                      Eigen::VectorXd::Constant(9, 0.5));
  ASSERT_NE(prior, nullptr);
  std::vector<double> residual(6), prior_residual(9), j0(36), j1(36);
  double* jacobians[] = {j0.data(), j1.data()};
  double sink = 0;
  const auto evaluate = [&] {
    for (const Factor* f : {static_cast<const Factor*>(between.get()), fej.get()}) {
      sink += f->Error(values);
      sink += f->Linearize(values, residual.data(), jacobians);
    }
    sink += prior->Error(values);
    sink += prior->Linearize(values, prior_residual.data(), nullptr);
  };
  evaluate();
  EXPECT_EQ(AllocationsOf(evaluate), 0);
  EXPECT_TRUE(std::isfinite(sink));
}

// The dense linearization into a kept system and scratch: nothing once they are sized.
TEST(SteadyStateAllocTest, LinearizeDenseWithScratchAllocatesNothingTheSecondTime) {
  SKIP_WITHOUT_COUNTING();
  const Values values = TwoPoses();
  std::vector<std::shared_ptr<const Factor>> factors;
  factors.push_back(std::make_shared<BetweenFactor<SE3>>(X(0), X(1), SE3(),
                                                         NoiseModel::Isotropic(6, 0.1)));
  factors.push_back(std::make_shared<BetweenFactor<Eigen::Vector3d>>(
      V(1), V(1), Eigen::Vector3d::Zero(), NoiseModel::Isotropic(3, 1.0)));
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(9, 9);
  factors.push_back(MarginalPriorFactor::FromHessian({X(1), V(1)}, values, H,
                                                     Eigen::VectorXd::Zero(9)));
  const std::vector<Key> ordering = {X(0), X(1), V(1)};
  DenseLinearSystem sys;
  DenseLinearizeScratch scratch;
  LinearizeDense(factors, values, ordering, &sys, &scratch);
  const DenseLinearSystem fresh = LinearizeDense(factors, values, ordering);
  EXPECT_EQ(AllocationsOf([&] { LinearizeDense(factors, values, ordering, &sys, &scratch); }), 0);
  // The same system as the allocating call's, bit for bit.
  EXPECT_EQ(sys.cost, fresh.cost);
  EXPECT_TRUE(sys.H == fresh.H);
  EXPECT_TRUE(sys.b == fresh.b);
}

// A two-parameter least-squares problem that itself allocates nothing.
class QuadraticProblem final : public TrustRegionProblem {
 public:
  QuadraticProblem() : x_(Eigen::VectorXd::Zero(2)), rhs_(2), candidate_{x_, x_} {}
  int NumParameters() const override { return 2; }
  double Linearize() override {
    const Eigen::Vector2d r = Residual(x_);
    rhs_ = -(A().transpose() * r);
    return 0.5 * r.squaredNorm();
  }
  const Eigen::VectorXd& Rhs() const override { return rhs_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override {
    const Eigen::Matrix2d h = A().transpose() * A();
    (*d)(0) = h(0, 0);
    (*d)(1) = h(1, 1);
  }
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* dx,
                   double* residual_dot, IterationSummary*) override {
    Eigen::Matrix2d h = A().transpose() * A();
    if (damping) h.diagonal() += Eigen::Vector2d((*damping)(0), (*damping)(1));
    const Eigen::Vector2d step = h.inverse() * Eigen::Vector2d(rhs(0), rhs(1));
    (*dx)(0) = step(0);
    (*dx)(1) = step(1);
    *residual_dot = 0;
    return true;
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    candidate_[slot](0) = x_(0) + step(0);
    candidate_[slot](1) = x_(1) + step(1);
    return 0.5 * Residual(candidate_[slot]).squaredNorm();
  }
  void AcceptCandidate(int slot) override { x_ = candidate_[slot]; }
  double StateNorm() const override { return x_.norm(); }
  void Reset() { x_.setZero(); }

 private:
  // A nonlinear residual (a few iterations): r = [x0^2 + x1 - 3, x0 - x1^2 + 1].
  static Eigen::Vector2d Residual(const Eigen::VectorXd& x) {
    return Eigen::Vector2d(x(0) * x(0) + x(1) - 3.0, x(0) - x(1) * x(1) + 1.0);
  }
  Eigen::Matrix2d A() const { return (Eigen::Matrix2d() << 2 * x_(0), 1, 1, -2 * x_(1)).finished(); }
  Eigen::VectorXd x_, rhs_;
  Eigen::VectorXd candidate_[2];
};

TEST(SteadyStateAllocTest, TrustRegionWithWorkspaceAllocatesNothingTheSecondTime) {
  SKIP_WITHOUT_COUNTING();
  TrustRegionOptions o;
  o.max_iterations = 50;
  const TrustRegionMinimizer minimizer(o);
  QuadraticProblem problem;
  const TrustRegionSummary plain = minimizer.Minimize(&problem);
  ASSERT_GT(plain.iterations.size(), 2u);
  TrustRegionWorkspace workspace;
  TrustRegionSummary summary;
  problem.Reset();
  minimizer.Minimize(&problem, &workspace, &summary);
  problem.Reset();
  EXPECT_EQ(AllocationsOf([&] { minimizer.Minimize(&problem, &workspace, &summary); }), 0);
  // The same run as without the workspace.
  EXPECT_EQ(summary.iterations.size(), plain.iterations.size());
  EXPECT_EQ(summary.final_cost, plain.final_cost);
  EXPECT_EQ(summary.termination, plain.termination);
}

// Bit equality of two pyramids' levels (intensities, gradients, |grad|^2).
void ExpectSamePyramid(const ImagePyramid& a, const ImagePyramid& b) {
  ASSERT_EQ(a.num_levels(), b.num_levels());
  for (int l = 0; l < a.num_levels(); ++l) {
    const PyramidLevel& la = a.level(l);
    const PyramidLevel& lb = b.level(l);
    ASSERT_EQ(la.width, lb.width);
    ASSERT_EQ(la.height, lb.height);
    ASSERT_EQ(la.data.size(), lb.data.size());
    EXPECT_EQ(std::memcmp(la.data.data(), lb.data.data(), la.data.size() * sizeof(la.data[0])), 0) << "level " << l;
    EXPECT_EQ(std::memcmp(la.grad_sq.data(), lb.grad_sq.data(), la.grad_sq.size() * sizeof(float)), 0)
        << "level " << l;
  }
}

// The frame pyramid of the VisualOdometry loop: rebuilt into the same object and scratch,
// a frame of the same size allocates nothing (float and 8-bit input), and the levels are
// those of a pyramid constructed anew. The coarse image of the frozen-frame check reuses its
// buffer the same way.
TEST(SteadyStateAllocTest, PyramidRebuiltIntoKeptStorageAllocatesNothing) {
  SKIP_WITHOUT_COUNTING();
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_a(SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3));
  const SE3 T_w_b = T_w_a * SE3(SO3::Exp(Eigen::Vector3d(0.01, 0.0, -0.02)), Eigen::Vector3d(0.05, 0.0, 0.02));
  const cv::Mat a = room.Render(cam, T_w_a), b = room.Render(cam, T_w_b);
  ASSERT_EQ(a.type(), CV_32FC1);
  ImagePyramid pyramid;
  ImagePyramid::BuildScratch scratch;
  pyramid.Build(a, 5, &scratch);
  ASSERT_EQ(pyramid.num_levels(), 5);
  EXPECT_EQ(AllocationsOf([&] { pyramid.Build(b, 5, &scratch); }), 0);
  EXPECT_GE(AllocationsOf([&] { ImagePyramid fresh(b, 5); }), 10);  // two vectors per level anew
  ExpectSamePyramid(pyramid, ImagePyramid(b, 5));
  // 8-bit frames (converted into the scratch's float image).
  cv::Mat a8, b8;
  a.convertTo(a8, CV_8U);
  b.convertTo(b8, CV_8U);
  pyramid.Build(a8, 5, &scratch);
  EXPECT_EQ(AllocationsOf([&] { pyramid.Build(b8, 5, &scratch); }), 0);
  ExpectSamePyramid(pyramid, ImagePyramid(b8, 5));
  // Fewer levels, then more again: the kept levels keep their storage.
  pyramid.Build(b, 3, &scratch);
  EXPECT_EQ(pyramid.num_levels(), 3);
  pyramid.Build(a, 5, &scratch);
  ExpectSamePyramid(pyramid, ImagePyramid(a, 5));
  cv::Mat coarse;
  pyramid.IntensityImageTo(2, &coarse);
  EXPECT_EQ(AllocationsOf([&] { pyramid.IntensityImageTo(2, &coarse); }), 0);
  EXPECT_EQ(cv::norm(coarse, pyramid.IntensityImage(2), cv::NORM_INF), 0.0);
  // Bad input: the same error as the constructor, the pyramid unchanged.
  EXPECT_THROW(pyramid.Build(cv::Mat(), 5, &scratch), std::invalid_argument);
  EXPECT_THROW(pyramid.Build(a, 0, &scratch), std::invalid_argument);
  ExpectSamePyramid(pyramid, ImagePyramid(a, 5));
}

// Tracking a frame against a reference with the caller's workspace: a repeat call
// allocates nothing (the next frame from the coarsest level; a start from a finer level
// once its iteration count has been seen), and the result is the allocating Track's bit
// for bit.
TEST(SteadyStateAllocTest, TrackingWithWorkspaceAllocatesNothingTheSecondTime) {
  SKIP_WITHOUT_COUNTING();
  const testing::TestRoom room;
  const PinholeCamera cam = testing::TestPinhole();
  const SE3 T_w_ref(SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3));
  cv::Mat depth;
  const ImagePyramid ref(room.Render(cam, T_w_ref, &depth), 5);
  std::vector<ReferencePoint> points;
  for (const SelectedPixel& p : PixelSelector().Select(ref, 2000)) {
    points.push_back({Eigen::Vector2d(p.x, p.y), 1.0 / depth.at<float>(p.y, p.x), 1.0});
  }
  ASSERT_GT(points.size(), 1000u);
  CoarseTracker tracker;
  tracker.SetReference(ref, cam, points);
  const SE3 T_w_c1 = T_w_ref * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.015, 0.02)), Eigen::Vector3d(0.03, -0.02, 0.04));
  const SE3 T_w_c2 = T_w_c1 * SE3(SO3::Exp(Eigen::Vector3d(0.0, 0.01, 0.0)), Eigen::Vector3d(0.01, 0.0, 0.01));
  const ImagePyramid cur1(room.Render(cam, T_w_c1), 5), cur2(room.Render(cam, T_w_c2), 5);
  CoarseTracker::TrackWorkspace workspace;
  const TrackingResult first = tracker.Track(cur1, SE3(), {}, -1, &workspace);
  ASSERT_EQ(first.status, TrackingStatus::kOk);
  ASSERT_GT(first.iterations, 0);
  for (const int coarsest : {-1, 2}) {
    const SE3 start = first.T_cur_ref;  // the next frame from the last one's pose
    if (coarsest >= 0) tracker.Track(cur2, start, first.brightness, coarsest, &workspace);
    TrackingResult again;
    EXPECT_EQ(AllocationsOf([&] { again = tracker.Track(cur2, start, first.brightness, coarsest, &workspace); }), 0)
        << "coarsest " << coarsest;
    TrackingResult plain;  // without a workspace: the core's vectors anew (seen by the counter)
    EXPECT_GT(AllocationsOf([&] { plain = tracker.Track(cur2, start, first.brightness, coarsest); }), 0);
    EXPECT_EQ(again.status, TrackingStatus::kOk);
    EXPECT_GT(again.iterations, 0);
    EXPECT_EQ(again.iterations, plain.iterations);
    EXPECT_EQ(again.rmse, plain.rmse);
    EXPECT_EQ(again.level_rmse, plain.level_rmse);
    EXPECT_EQ(again.num_residuals, plain.num_residuals);
    EXPECT_EQ(std::memcmp(again.T_cur_ref.matrix().data(), plain.T_cur_ref.matrix().data(), 16 * sizeof(double)), 0);
    EXPECT_EQ(again.information_right, plain.information_right);
  }
}

// The window in the vio System's mode (external keyframes every 7 frames, a relative-pose
// measurement per frame, the IMU between): allocations per AddFrame / MarkNewestKeyframe in
// steady state. Before the workspaces (main 7c5efd4) the window took 436 per frame in a
// V1_01 vio run (scripts/alloc_profile.sh), 131 after: the dense system, its factorization
// and the candidate estimates were built anew on every iteration.
TEST(SteadyStateAllocTest, BackendWindowUpdateStaysWithinItsPerFrameBound) {
  SKIP_WITHOUT_COUNTING();
  ReplayOptions ro;
  const SyntheticScenario sc = MakeSyntheticScenario(8.0, ro.backend.imu, 3);
  BackendOptions bo;
  bo.external_keyframes = true;
  SlidingWindowBackend backend(bo, [](const std::string&) {});
  backend.Initialize(sc.gt.states[0].t_ns, sc.gt.states[0].T_w_b, *sc.gt.states[0].v_w_b, ImuBias());
  uint64_t ref = 0;
  size_t ref_index = 0;
  UpdateReport report;
  const auto step = [&](size_t i) {
    RelativePoseMeasurement m;
    m.ref_frame_id = ref;
    m.T_ref_cur = (sc.gt.states[ref_index].T_w_b * bo.T_b_c).inverse() * (sc.gt.states[i].T_w_b * bo.T_b_c);
    m.information = Matrix6d::Identity() * 1e4;
    const uint64_t id = backend.AddFrame(sc.gt.states[i].t_ns, sc.imu, m, &report);
    if ((i / 10) % 7 == 0) {
      backend.MarkNewestKeyframe(&report);
      ref = id;
      ref_index = i;
    }
  };
  size_t i = 10;
  for (; i < 700; i += 10) step(i);  // warm-up: 69 frames, ~10 keyframes
  int frames = 0;
  const long calls = AllocationsOf([&] {
    for (; i + 10 < sc.gt.states.size(); i += 10, ++frames) step(i);
  });
  ASSERT_GE(frames, 70);
  const double per_frame = static_cast<double>(calls) / frames;
  RecordProperty("allocations_per_frame", std::to_string(per_frame));
  std::cout << "backend allocations per frame (steady state): " << per_frame << " over " << frames
            << " frames\n";
  EXPECT_LT((backend.Newest().T_w_b.translation() - sc.gt.states[i - 10].T_w_b.translation()).norm(), 0.05);
  EXPECT_LE(per_frame, kBackendAllocationsPerFrameBound);
}

}  // namespace
}  // namespace dvio
