// Coarse-to-fine direct alignment (PAPER.md eq. 12-13; DSO TPAMI 2018, sec. IV-A).
#include "dvio/frontend/coarse_tracker.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>

#include "dvio/frontend/cpu_features.h"
#include "dvio/solvers/trust_region.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace dvio {

TrustRegionOptions TrackerTrustRegionOptions(const CoarseTrackerOptions& options, int max_iterations) {
  TrustRegionOptions o = MultiplicativeLmOptions({.max_iterations = max_iterations,
                                                  .initial_lambda = options.lambda_initial,
                                                  .lambda_decrease = options.lambda_decrease,
                                                  .lambda_increase = options.lambda_increase,
                                                  .min_lambda = options.lambda_min,
                                                  .max_lambda = options.lambda_max});
  o.step_norm_tolerance = options.convergence_step;
  o.function_tolerance = options.min_relative_decrease;  // < 0: off
  o.max_consecutive_rejections = options.max_consecutive_rejections;  // 0: off
  return o;
}

namespace {

using Matrix8d = Eigen::Matrix<double, 8, 8>;
using Vector8d = Eigen::Matrix<double, 8, 1>;

// One pyramid level of the tracker as a trust-region problem over [dtheta, dp, a, b]
// (frontend left increment T <- (Exp(dtheta), dp) T). Its cost is the mean energy per
// valid residual, which is what the accept test compares (the set of valid residuals
// changes with the pose); a candidate's Linearize (H, g) is computed with its energy and
// kept, so an accepted step costs no extra accumulation.
class TrackerLevelProblem final : public TrustRegionProblem {
 public:
  using Prior = std::function<void(const AffineBrightness&, double*, Matrix8d*, Vector8d*)>;
  struct State {
    SE3 T;
    AffineBrightness ab;
    Matrix8d H;
    Vector8d g;
    double E = 0;
    int n = 0, n_out = 0;
  };
  // rhs: the caller's vector for b = -g (kept between levels and frames).
  TrackerLevelProblem(const CoarseTracker& tracker, const ImagePyramid& current, int level, double cutoff,
                      const Prior& prior, State start, Eigen::VectorXd* rhs)
      : tracker_(tracker),
        current_(current),
        level_(level),
        cutoff_(cutoff),
        prior_(prior),
        state_(std::move(start)),
        b_(*rhs) {}
  const State& state() const { return state_; }

  int NumParameters() const override { return 8; }
  double Linearize() override {
    b_ = -state_.g;
    return MeanEnergy(state_);
  }
  const Eigen::VectorXd& Rhs() const override { return b_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override { *d = state_.H.diagonal(); }
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* dx, double* residual_dot,
                   IterationSummary* it) override {
    // D = diag(H) (Scaling::kDiagonal): H_ii + lambda H_ii as the product H_ii (1 + lambda).
    Matrix8d Hl = state_.H;
    if (damping) {
      for (int i = 0; i < 8; ++i) Hl(i, i) *= 1.0 + it->lambda;
    }
    const Vector8d inc = Hl.ldlt().solve(Vector8d(rhs));
    *dx = inc;
    *residual_dot = 0;
    return inc.allFinite();
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    const CoarseTrackerOptions& o = tracker_.options();
    State& c = candidate_[slot];
    c.T = ApplyLeftIncrement(state_.T, step.head<6>());
    c.ab = {state_.ab.a + (o.estimate_a ? step[6] : 0.0), state_.ab.b + (o.estimate_b ? step[7] : 0.0)};
    c.E = tracker_.Linearize(current_, level_, c.T, c.ab, cutoff_, &c.H, &c.g, &c.n, &c.n_out);
    prior_(c.ab, &c.E, &c.H, &c.g);
    return c.n >= 6 ? MeanEnergy(c) : std::numeric_limits<double>::infinity();
  }
  void AcceptCandidate(int slot) override { std::swap(state_, candidate_[slot]); }
  double StateNorm() const override { return 0.0; }
  double StepNorm(const Eigen::VectorXd& dx) const override { return Vector8d(dx).norm(); }

 private:
  static double MeanEnergy(const State& s) { return s.E / std::max(1, s.n); }
  const CoarseTracker& tracker_;
  const ImagePyramid& current_;
  const int level_;
  const double cutoff_;
  const Prior& prior_;
  State state_;
  State candidate_[2];
  Eigen::VectorXd& b_;
};

}  // namespace

const char* ToString(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kOk: return "ok";
    case TrackingStatus::kNoReference: return "no_reference";
    case TrackingStatus::kTooFewPoints: return "too_few_points";
    case TrackingStatus::kDiverged: return "diverged";
  }
  return "unknown";
}

CoarseTracker::CoarseTracker(const CoarseTrackerOptions& options) : options_(options) {
  if (options_.num_levels > kMaxTrackerLevels) {
    throw std::invalid_argument("CoarseTracker: num_levels " + std::to_string(options_.num_levels) + " above " +
                                std::to_string(kMaxTrackerLevels));
  }
}

SE3 ConstantVelocityStart(const SE3& T_last_ref, const SE3& T_prev_ref) {
  return (T_last_ref * T_prev_ref.inverse()) * T_last_ref;
}

void CoarseTracker::SetReference(const ImagePyramid& reference, const PinholeCamera& camera,
                                 const std::vector<ReferencePoint>& points) {
  // Buffers are reused from the previous reference (a keyframe's SetReference allocated ~7000
  // times through a std::map of cells; now nothing once the vectors have grown).
  const int n = std::min(options_.num_levels, reference.num_levels());
  levels_.resize(n);
  const float border = kPatternRadius + 1.0f;
  for (int l = 0; l < n; ++l) {
    Level& level = levels_[l];
    level.camera = camera.AtLevel(l);
    level.points.clear();
    level.ray_x.clear();
    level.ray_y.clear();
    level.idepth.clear();
    level.ref.clear();
    const PyramidLevel& img = reference.level(l);
    // Cell averages (weighted) of pixel and inverse depth; level 0 keeps every point. Cells
    // are (row, column) of the rounded level-l pixel, summed in point order and emitted in
    // (row, column) order: a stable sort of the points by cell, then one pass over the runs.
    std::vector<CellAccumulator>& accs = cell_scratch_;
    accs.clear();
    const double s = std::ldexp(1.0, -l);
    for (const ReferencePoint& p : points) {
      if (!(p.idepth > 0.0) || !std::isfinite(p.idepth) || !(p.weight > 0.0)) continue;
      const double x = (p.pixel.x() + 0.5) * s - 0.5, y = (p.pixel.y() + 0.5) * s - 0.5;
      accs.push_back({static_cast<int>(std::lround(y)), static_cast<int>(std::lround(x)), p.weight, p.weight * x,
                      p.weight * y, p.weight * p.idepth});
    }
    if (l > 0) {
      StableSortByRowCol(&accs, &cell_sort_scratch_, &cell_sort_counts_);
      size_t out = 0;
      for (size_t i = 0; i < accs.size();) {
        CellAccumulator c{accs[i].row, accs[i].col, 0.0, 0.0, 0.0, 0.0};
        size_t j = i;
        for (; j < accs.size() && accs[j].row == c.row && accs[j].col == c.col; ++j) {
          c.w += accs[j].w;
          c.x += accs[j].x;
          c.y += accs[j].y;
          c.idepth += accs[j].idepth;
        }
        accs[out++] = c;
        i = j;
      }
      accs.resize(out);
    }
    for (const CellAccumulator& a : accs) {
      LevelPoint lp;
      lp.pixel = Eigen::Vector2d(a.x / a.w, a.y / a.w);
      lp.idepth = a.idepth / a.w;
      if (!img.Inside(static_cast<float>(lp.pixel.x()), static_cast<float>(lp.pixel.y()), border)) continue;
      lp.ray = Eigen::Vector3d((lp.pixel.x() - level.camera.cx()) / level.camera.fx(),
                               (lp.pixel.y() - level.camera.cy()) / level.camera.fy(), 1.0);
      for (int k = 0; k < kPatternSize; ++k) {
        lp.ref_intensity[k] = img.InterpolateIntensity(
            static_cast<float>(lp.pixel.x() + kResidualPattern[k][0]),
            static_cast<float>(lp.pixel.y() + kResidualPattern[k][1]));
      }
      level.points.push_back(lp);
      level.ray_x.push_back(lp.ray.x());
      level.ray_y.push_back(lp.ray.y());
      level.idepth.push_back(lp.idepth);
      level.ref.push_back(lp.ref_intensity);
    }
  }
}

// The batched kernel (tracker.simd = auto). Per projected point the 8 pattern pixels are one
// group of lanes: bilinear (I, dI/dx, dI/dy) with Eigen's 4-float packets, then, per lane, the
// residual's full Jacobian over [dtheta, dp, a, b] written out from (mx, my, q = rho / z)
// (the rows of d u / d xi, photometric_residual.cc) and H += w J J^T (upper triangle), g +=
// w r J accumulated lane by lane (float blocks, double totals); the lanes are summed once at
// the end. Lane arithmetic has no cross-lane reduction and no FMA contraction (neither the
// default x86-64 nor the "avx2" clone enables FMA), so the AVX2 clone, the SSE2 build and a
// scalar build give the same bits.
namespace {

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define DVIO_TRACKER_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define DVIO_TRACKER_CLONES
#endif

constexpr int kL = kPatternSize;  // lanes per point
static_assert(kL == 8, "the batched kernels assume DSO's 8-pixel pattern");
constexpr int kNumH = 36;         // upper triangle of the 8x8 normal equations

struct TrackerKernelInput {
  const double* ray_x;
  const double* ray_y;
  const double* idepth;
  const std::array<float, kPatternSize>* ref;
  size_t n;
  double R[9], t[3];
  double fx, fy, cx, cy;
  const float* image;  // (I, dI/dx, dI/dy) per pixel
  int width, height;
  float border;
  double ea, b, cutoff, huber;
  bool est_a, est_b;
};

// A point's projection into the current frame, shared by the lane kernel and the AVX2 kernel
// (the same operations, so the same bits): false behind the camera or outside the border.
struct TrackerProjection {
  float u, v;       // pixel coordinates at the level
  float q, mx, my;  // inverse depth / z and the normalized coordinates (the Jacobian's)
};
inline bool ProjectTrackerPoint(const TrackerKernelInput& in, size_t i, float x_hi, float y_hi,
                                TrackerProjection* out) {
  const double rx = in.ray_x[i], ry = in.ray_y[i], rho = in.idepth[i];
  const double X0 = in.R[0] * rx + in.R[1] * ry + in.R[2] + rho * in.t[0];
  const double X1 = in.R[3] * rx + in.R[4] * ry + in.R[5] + rho * in.t[1];
  const double X2 = in.R[6] * rx + in.R[7] * ry + in.R[8] + rho * in.t[2];
  if (!(X2 > 1e-9)) return false;
  const double iz = 1.0 / X2, mx = X0 * iz, my = X1 * iz;
  const float uf = static_cast<float>(in.fx * mx + in.cx), vf = static_cast<float>(in.fy * my + in.cy);
  if (!(uf >= in.border && vf >= in.border && uf < x_hi && vf < y_hi)) return false;
  *out = {uf, vf, static_cast<float>(rho * iz), static_cast<float>(mx), static_cast<float>(my)};
  return true;
}

// The per-call constants of both kernels (the lane kernel and the AVX2 one must use the same).
struct TrackerKernelConstants {
  explicit TrackerKernelConstants(const TrackerKernelInput& in)
      : w(in.width),
        x_hi(static_cast<float>(in.width - 1) - in.border),
        y_hi(static_cast<float>(in.height - 1) - in.border),
        ja_scale(in.est_a ? static_cast<float>(-in.ea) : 0.0f),
        jb(in.est_b ? -1.0f : 0.0f),
        fx(static_cast<float>(in.fx)),
        fy(static_cast<float>(in.fy)),
        cutoff_sq(in.cutoff * in.cutoff),
        k(in.huber) {
    for (int p = 0; p < kL; ++p) offset[p] = 3 * (static_cast<ptrdiff_t>(kResidualPattern[p][1]) * w + kResidualPattern[p][0]);
  }
  int w;
  float x_hi, y_hi;
  float ja_scale, jb;  // the affine Jacobians' factors (0 where a / b is not estimated)
  float fx, fy;
  double cutoff_sq, k;  // outlier cutoff^2, Huber threshold
  ptrdiff_t offset[kL];  // pattern offsets in floats of the (I, dI/dx, dI/dy) image
};

struct TrackerLanes {
  double h[kNumH][kL];
  double g[kL][kL];  // g[j][lane]
  double e[kL];
  double n_out[kL];
  size_t n_points;
};

// Points per float block: the lanes' H and g are summed in float over this many points, then
// added to the double totals (DSO's accumulators do the same), which keeps the float sums
// short (relative rounding ~1e-7) at half the vector work of double lanes.
constexpr int kBlock = 32;

DVIO_TRACKER_CLONES
void AccumulateTrackerLevel(const TrackerKernelInput& in, TrackerLanes* out) {
  TrackerLanes lanes;  // local: no aliasing with the inputs
  TrackerLanes* acc = &lanes;
  std::fill(&acc->h[0][0], &acc->h[0][0] + kNumH * kL, 0.0);
  std::fill(&acc->g[0][0], &acc->g[0][0] + kL * kL, 0.0);
  std::fill(acc->e, acc->e + kL, 0.0);
  std::fill(acc->n_out, acc->n_out + kL, 0.0);
  acc->n_points = 0;
  alignas(32) float bh[kNumH][kL], bg[kL][kL];
  auto clear_block = [&] {
    std::fill(&bh[0][0], &bh[0][0] + kNumH * kL, 0.0f);
    std::fill(&bg[0][0], &bg[0][0] + kL * kL, 0.0f);
  };
  auto flush_block = [&] {
    for (int j = 0; j < kNumH; ++j) {
      for (int p = 0; p < kL; ++p) acc->h[j][p] += bh[j][p];
    }
    for (int j = 0; j < kL; ++j) {
      for (int p = 0; p < kL; ++p) acc->g[j][p] += bg[j][p];
    }
    clear_block();
  };
  clear_block();
  int in_block = 0;
  const auto& [w, x_hi, y_hi, ja_scale, jb, fx, fy, cutoff_sq, k, offset] = TrackerKernelConstants(in);
  for (size_t i = 0; i < in.n; ++i) {
    TrackerProjection pr;
    if (!ProjectTrackerPoint(in, i, x_hi, y_hi, &pr)) continue;
    const float uf = pr.u, vf = pr.v;
    ++acc->n_points;
    // Bilinear samples: the pattern's offsets are whole pixels, so all 8 share the centre's
    // weights (PyramidLevel::Interpolate at float(u + o_k) differs only where u + o_k
    // crosses a power of two, by one float rounding of the weight). One 4-float packet per
    // pattern pixel: (I, dI/dx, dI/dy, unused).
    const int ix = static_cast<int>(uf), iy = static_cast<int>(vf);
    const float dx = uf - ix, dy = vf - iy;
    const float w00 = (1 - dx) * (1 - dy), w10 = dx * (1 - dy), w01 = (1 - dx) * dy, w11 = dx * dy;
    const float* centre = in.image + 3 * (static_cast<ptrdiff_t>(iy) * w + ix);
    alignas(16) float S[kL][4];
    for (int p = 0; p < kL; ++p) {
      const float* q0 = centre + offset[p];
      const float* q1 = q0 + 3 * w;
      // Four floats from a 3-float pixel: the fourth is the next pixel's I (unused); the
      // border keeps every read inside the image.
      Eigen::Map<Eigen::Vector4f, Eigen::Aligned16> sample(S[p]);
      sample = w00 * Eigen::Map<const Eigen::Vector4f>(q0) + w10 * Eigen::Map<const Eigen::Vector4f>(q0 + 3) +
               w01 * Eigen::Map<const Eigen::Vector4f>(q1) + w11 * Eigen::Map<const Eigen::Vector4f>(q1 + 3);
    }
    const std::array<float, kPatternSize>& ref = in.ref[i];
    // Residual and Huber in double (the energy and the outlier test as the original); the
    // Jacobian and the block sums in float. Lane loops without branches (selects only), so
    // that they vectorize: with m = min(|r|, k), m (2 |r| - m) is r^2 (|r| <= k) or
    // k (2 |r| - k), and k / max(|r|, k) the weight, both exactly as the original's branches.
    alignas(32) float r[kL], wt[kL];
    for (int p = 0; p < kL; ++p) {
      const double rd = static_cast<double>(S[p][0]) - (in.ea * ref[p] + in.b);
      const double ar = std::abs(rd);
      const double m = std::min(ar, k);
      const bool inlier = ar <= in.cutoff;
      acc->e[p] += inlier ? m * (2.0 * ar - m) : cutoff_sq;
      acc->n_out[p] += inlier ? 0.0 : 1.0;
      wt[p] = static_cast<float>(inlier ? k / std::max(ar, k) : 0.0);
      r[p] = static_cast<float>(rd);
    }
    const float q = pr.q, mxf = pr.mx, myf = pr.my;
    const float mxmy = mxf * myf, mx2 = 1.0f + mxf * mxf, my2 = 1.0f + myf * myf;
    alignas(32) float J[kL][kL], wJ[kL][kL];
    for (int p = 0; p < kL; ++p) {
      const float gx = fx * S[p][1], gy = fy * S[p][2];
      J[0][p] = -gx * mxmy - gy * my2;
      J[1][p] = gx * mx2 + gy * mxmy;
      J[2][p] = gy * mxf - gx * myf;
      J[3][p] = q * gx;
      J[4][p] = q * gy;
      J[5][p] = -q * (gx * mxf + gy * myf);
      J[6][p] = ja_scale * ref[p];
      J[7][p] = jb;
    }
    for (int j = 0; j < kL; ++j) {
      for (int p = 0; p < kL; ++p) wJ[j][p] = wt[p] * J[j][p];
    }
    int idx = 0;
    for (int a = 0; a < kL; ++a) {
      for (int c = a; c < kL; ++c, ++idx) {
        for (int p = 0; p < kL; ++p) bh[idx][p] += wJ[a][p] * J[c][p];
      }
    }
    for (int j = 0; j < kL; ++j) {
      for (int p = 0; p < kL; ++p) bg[j][p] += wJ[j][p] * r[p];
    }
    if (++in_block == kBlock) {
      flush_block();
      in_block = 0;
    }
  }
  if (in_block > 0) flush_block();
  *out = lanes;
}

#if defined(__GNUC__) && defined(__x86_64__)
#define DVIO_TRACKER_AVX2 1
// AccumulateTrackerLevel written with AVX2 intrinsics (tracker.avx2_kernel): the 8 pattern
// pixels are the 8 float lanes (4 + 4 double lanes for the residual and Huber), and every
// lane does the operations of the loop above in the same order, without FMA: the bilinear
// sum ((w00 A + w10 B) + w01 C) + w11 D per (I, dI/dx, dI/dy) packet, the residual and
// weight in double (k / max(|r|, k) with the same selects), the Jacobian rows, and the
// float block / double total sums. So its output has the lane loop's bits (GCC's "avx2"
// clone of that loop leaves the double Huber part and the packet transposes scalar).
// Block sums into the double totals (t += double(b)), then the block is cleared.
__attribute__((target("avx2"))) inline void FlushTrackerRowAvx2(float* b, double* t) {
  const __m256 v = _mm256_load_ps(b);
  _mm256_store_pd(t, _mm256_add_pd(_mm256_load_pd(t), _mm256_cvtps_pd(_mm256_castps256_ps128(v))));
  _mm256_store_pd(t + 4, _mm256_add_pd(_mm256_load_pd(t + 4), _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1))));
  _mm256_store_ps(b, _mm256_setzero_ps());
}
__attribute__((target("avx2"))) inline void FlushTrackerBlockAvx2(float (*bh)[kL], float (*bg)[kL], double (*h)[kL],
                                                                   double (*g)[kL]) {
  for (int j = 0; j < kNumH; ++j) FlushTrackerRowAvx2(bh[j], h[j]);
  for (int j = 0; j < kL; ++j) FlushTrackerRowAvx2(bg[j], g[j]);
}

__attribute__((target("avx2"))) void AccumulateTrackerLevelAvx2(const TrackerKernelInput& in, TrackerLanes* out) {
  alignas(32) float bh[kNumH][kL], bg[kL][kL];
  alignas(32) double h[kNumH][kL], g[kL][kL];
  std::fill(&h[0][0], &h[0][0] + kNumH * kL, 0.0);
  std::fill(&g[0][0], &g[0][0] + kL * kL, 0.0);
  std::fill(&bh[0][0], &bh[0][0] + kNumH * kL, 0.0f);
  std::fill(&bg[0][0], &bg[0][0] + kL * kL, 0.0f);
  size_t n_points = 0;
  int in_block = 0;
  const auto& [w, x_hi, y_hi, ja_scale, jb, fx, fy, cutoff_sq, k, offset] = TrackerKernelConstants(in);
  const __m256d v_ea = _mm256_set1_pd(in.ea), v_b = _mm256_set1_pd(in.b), v_k = _mm256_set1_pd(k);
  const __m256d v_cut = _mm256_set1_pd(in.cutoff), v_cut_sq = _mm256_set1_pd(cutoff_sq);
  const __m256d v_two = _mm256_set1_pd(2.0), v_one_d = _mm256_set1_pd(1.0), v_zero_d = _mm256_setzero_pd();
  const __m256d sign_d = _mm256_set1_pd(-0.0);
  const __m256 sign_f = _mm256_set1_ps(-0.0f);
  const __m256 v_fx = _mm256_set1_ps(fx), v_fy = _mm256_set1_ps(fy), v_ja = _mm256_set1_ps(ja_scale);
  const __m256 v_jb = _mm256_set1_ps(jb);
  __m256d e_lo = v_zero_d, e_hi = v_zero_d, o_lo = v_zero_d, o_hi = v_zero_d;
  for (size_t i = 0; i < in.n; ++i) {
    TrackerProjection pr;
    if (!ProjectTrackerPoint(in, i, x_hi, y_hi, &pr)) continue;
    const float uf = pr.u, vf = pr.v;
    ++n_points;
    const int ix = static_cast<int>(uf), iy = static_cast<int>(vf);
    const float dx = uf - ix, dy = vf - iy;
    const __m128 w00 = _mm_set1_ps((1 - dx) * (1 - dy)), w10 = _mm_set1_ps(dx * (1 - dy));
    const __m128 w01 = _mm_set1_ps((1 - dx) * dy), w11 = _mm_set1_ps(dx * dy);
    const float* centre = in.image + 3 * (static_cast<ptrdiff_t>(iy) * w + ix);
    __m128 S[kL];
    for (int p = 0; p < kL; ++p) {
      const float* q0 = centre + offset[p];
      const float* q1 = q0 + 3 * w;
      __m128 s = _mm_mul_ps(w00, _mm_loadu_ps(q0));
      s = _mm_add_ps(s, _mm_mul_ps(w10, _mm_loadu_ps(q0 + 3)));
      s = _mm_add_ps(s, _mm_mul_ps(w01, _mm_loadu_ps(q1)));
      S[p] = _mm_add_ps(s, _mm_mul_ps(w11, _mm_loadu_ps(q1 + 3)));
    }
    _MM_TRANSPOSE4_PS(S[0], S[1], S[2], S[3]);
    _MM_TRANSPOSE4_PS(S[4], S[5], S[6], S[7]);
    // S[0] | S[4]: I of pixels 0-3 | 4-7; S[1] | S[5]: dI/dx; S[2] | S[6]: dI/dy.
    const __m256 ref = _mm256_loadu_ps(in.ref[i].data());
    __m128 r_half[2], wt_half[2];
    for (int hh = 0; hh < 2; ++hh) {
      const __m256d Id = _mm256_cvtps_pd(S[4 * hh]);
      const __m256d refd = _mm256_cvtps_pd(hh == 0 ? _mm256_castps256_ps128(ref) : _mm256_extractf128_ps(ref, 1));
      const __m256d rd = _mm256_sub_pd(Id, _mm256_add_pd(_mm256_mul_pd(v_ea, refd), v_b));
      const __m256d ar = _mm256_andnot_pd(sign_d, rd);
      const __m256d m = _mm256_min_pd(v_k, ar);  // (k < ar) ? k : ar = std::min(ar, k)
      const __m256d inlier = _mm256_cmp_pd(ar, v_cut, _CMP_LE_OQ);
      const __m256d e = _mm256_blendv_pd(v_cut_sq, _mm256_mul_pd(m, _mm256_sub_pd(_mm256_mul_pd(v_two, ar), m)), inlier);
      const __m256d o = _mm256_blendv_pd(v_one_d, v_zero_d, inlier);
      // (ar < k) ? k : ar = std::max(ar, k)
      const __m256d wt = _mm256_blendv_pd(v_zero_d, _mm256_div_pd(v_k, _mm256_max_pd(v_k, ar)), inlier);
      if (hh == 0) {
        e_lo = _mm256_add_pd(e_lo, e);
        o_lo = _mm256_add_pd(o_lo, o);
      } else {
        e_hi = _mm256_add_pd(e_hi, e);
        o_hi = _mm256_add_pd(o_hi, o);
      }
      wt_half[hh] = _mm256_cvtpd_ps(wt);
      r_half[hh] = _mm256_cvtpd_ps(rd);
    }
    const __m256 r = _mm256_set_m128(r_half[1], r_half[0]), wt = _mm256_set_m128(wt_half[1], wt_half[0]);
    const float qs = pr.q, mxs = pr.mx, mys = pr.my;
    const __m256 q = _mm256_set1_ps(qs), mxf = _mm256_set1_ps(mxs), myf = _mm256_set1_ps(mys);
    const __m256 mxmy = _mm256_set1_ps(mxs * mys), mx2 = _mm256_set1_ps(1.0f + mxs * mxs);
    const __m256 my2 = _mm256_set1_ps(1.0f + mys * mys);
    const __m256 gx = _mm256_mul_ps(v_fx, _mm256_set_m128(S[5], S[1]));
    const __m256 gy = _mm256_mul_ps(v_fy, _mm256_set_m128(S[6], S[2]));
    __m256 J[kL];
    J[0] = _mm256_sub_ps(_mm256_mul_ps(_mm256_xor_ps(gx, sign_f), mxmy), _mm256_mul_ps(gy, my2));
    J[1] = _mm256_add_ps(_mm256_mul_ps(gx, mx2), _mm256_mul_ps(gy, mxmy));
    J[2] = _mm256_sub_ps(_mm256_mul_ps(gy, mxf), _mm256_mul_ps(gx, myf));
    J[3] = _mm256_mul_ps(q, gx);
    J[4] = _mm256_mul_ps(q, gy);
    J[5] = _mm256_mul_ps(_mm256_xor_ps(q, sign_f), _mm256_add_ps(_mm256_mul_ps(gx, mxf), _mm256_mul_ps(gy, myf)));
    J[6] = _mm256_mul_ps(v_ja, ref);
    J[7] = v_jb;
    int idx = 0;
    for (int a = 0; a < kL; ++a) {
      const __m256 wJa = _mm256_mul_ps(wt, J[a]);
      for (int c = a; c < kL; ++c, ++idx) {
        _mm256_store_ps(bh[idx], _mm256_add_ps(_mm256_load_ps(bh[idx]), _mm256_mul_ps(wJa, J[c])));
      }
      _mm256_store_ps(bg[a], _mm256_add_ps(_mm256_load_ps(bg[a]), _mm256_mul_ps(wJa, r)));
    }
    if (++in_block == kBlock) {
      FlushTrackerBlockAvx2(bh, bg, h, g);
      in_block = 0;
    }
  }
  if (in_block > 0) FlushTrackerBlockAvx2(bh, bg, h, g);
  std::copy(&h[0][0], &h[0][0] + kNumH * kL, &out->h[0][0]);
  std::copy(&g[0][0], &g[0][0] + kL * kL, &out->g[0][0]);
  _mm256_storeu_pd(out->e, e_lo);
  _mm256_storeu_pd(out->e + 4, e_hi);
  _mm256_storeu_pd(out->n_out, o_lo);
  _mm256_storeu_pd(out->n_out + 4, o_hi);
  out->n_points = n_points;
}

#else
#define DVIO_TRACKER_AVX2 0
#endif

}  // namespace

bool CoarseTrackerAvx2KernelAvailable() {
#if DVIO_TRACKER_AVX2
  return CpuHasAvx2();
#else
  return false;
#endif
}

double CoarseTracker::Linearize(const ImagePyramid& current, int level_index, const SE3& T_cur_ref,
                                const AffineBrightness& ab, double cutoff, Eigen::Matrix<double, 8, 8>* H,
                                Eigen::Matrix<double, 8, 1>* g, int* num_residuals, int* num_outliers) const {
  return options_.simd == SimdMode::kOff
             ? LinearizeOriginal(current, level_index, T_cur_ref, ab, cutoff, H, g, num_residuals, num_outliers)
             : LinearizeBatched(current, level_index, T_cur_ref, ab, cutoff, H, g, num_residuals, num_outliers);
}

double CoarseTracker::LinearizeBatched(const ImagePyramid& current, int level_index, const SE3& T_cur_ref,
                                       const AffineBrightness& ab, double cutoff, Eigen::Matrix<double, 8, 8>* H,
                                       Eigen::Matrix<double, 8, 1>* g, int* num_residuals, int* num_outliers) const {
  const Level& level = levels_.at(level_index);
  const PyramidLevel& img = current.level(level_index);
  TrackerKernelInput in;
  in.ray_x = level.ray_x.data();
  in.ray_y = level.ray_y.data();
  in.idepth = level.idepth.data();
  in.ref = level.ref.data();
  in.n = level.ray_x.size();
  const Eigen::Matrix3d R = T_cur_ref.rotation().matrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) in.R[3 * r + c] = R(r, c);
    in.t[r] = T_cur_ref.translation()[r];
  }
  in.fx = level.camera.fx();
  in.fy = level.camera.fy();
  in.cx = level.camera.cx();
  in.cy = level.camera.cy();
  in.image = img.data.empty() ? nullptr : img.data[0].data();
  in.width = img.width;
  in.height = img.height;
  in.border = kPatternRadius + 1.0f;
  in.ea = std::exp(ab.a);
  in.b = ab.b;
  in.cutoff = cutoff;
  in.huber = options_.huber_threshold;
  in.est_a = options_.estimate_a;
  in.est_b = options_.estimate_b;
  TrackerLanes acc;
#if DVIO_TRACKER_AVX2
  if (options_.avx2_kernel && CpuHasAvx2()) {
    AccumulateTrackerLevelAvx2(in, &acc);
  } else {
    AccumulateTrackerLevel(in, &acc);
  }
#else
  AccumulateTrackerLevel(in, &acc);
#endif
  H->setZero();
  g->setZero();
  double energy = 0.0, n_out = 0.0;
  int idx = 0;
  for (int a = 0; a < kL; ++a) {
    for (int c = a; c < kL; ++c, ++idx) {
      double s = 0.0;
      for (int p = 0; p < kL; ++p) s += acc.h[idx][p];
      (*H)(a, c) = s;
    }
    double s = 0.0;
    for (int p = 0; p < kL; ++p) s += acc.g[a][p];
    (*g)(a) = s;
  }
  for (int p = 0; p < kL; ++p) {
    energy += acc.e[p];
    n_out += acc.n_out[p];
  }
  *num_residuals = static_cast<int>(acc.n_points) * kPatternSize;
  *num_outliers = static_cast<int>(n_out);
  *H = H->selfadjointView<Eigen::Upper>();
  if (!options_.estimate_a) (*H)(6, 6) = 1.0;
  if (!options_.estimate_b) (*H)(7, 7) = 1.0;
  return energy;
}

double CoarseTracker::LinearizeOriginal(const ImagePyramid& current, int level_index, const SE3& T_cur_ref,
                                const AffineBrightness& ab, double cutoff,
                                Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g,
                                int* num_residuals, int* num_outliers) const {
  const Level& level = levels_.at(level_index);
  const PyramidLevel& img = current.level(level_index);
  H->setZero();
  g->setZero();
  *num_residuals = 0;
  *num_outliers = 0;
  double energy = 0.0;
  const double ea = std::exp(ab.a), k = options_.huber_threshold;
  const float border = kPatternRadius + 1.0f;
  const bool est_a = options_.estimate_a, est_b = options_.estimate_b;
  for (const LevelPoint& p : level.points) {
    Eigen::Vector2d u;
    Matrix26 d_u_d_xi;
    if (!ProjectReferencePoint(level.camera, T_cur_ref, p.ray, p.idepth, &u, &d_u_d_xi)) continue;
    if (!img.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), border)) continue;
    // Factored accumulation (DSO): the pattern shares d u / d xi (D, 2x6), so the pose part
    // of J is grad^T D and the point's normal equations are D^T (sum w grad grad^T) D etc.;
    // sums in the 2-D gradient space, mapped through D once per point.
    Eigen::Matrix2d gg = Eigen::Matrix2d::Zero();
    Eigen::Vector2d g_a = Eigen::Vector2d::Zero(), g_b = Eigen::Vector2d::Zero(), g_r = Eigen::Vector2d::Zero();
    double aa = 0.0, ab_ = 0.0, bb = 0.0, ra = 0.0, rb = 0.0;
    bool any = false;
    for (int i = 0; i < kPatternSize; ++i) {
      const Eigen::Vector3f s = img.Interpolate(static_cast<float>(u.x() + kResidualPattern[i][0]),
                                                static_cast<float>(u.y() + kResidualPattern[i][1]));
      const double r = s[0] - (ea * p.ref_intensity[i] + ab.b);
      ++*num_residuals;
      const double abs_r = std::abs(r);
      if (abs_r > cutoff) {
        ++*num_outliers;
        energy += cutoff * cutoff;
        continue;
      }
      const double w = abs_r <= k ? 1.0 : k / abs_r;
      energy += abs_r <= k ? r * r : k * (2.0 * abs_r - k);
      const Eigen::Vector2d grad(s[1], s[2]);
      const double ja = est_a ? -ea * p.ref_intensity[i] : 0.0, jb = est_b ? -1.0 : 0.0;
      const Eigen::Vector2d wg = w * grad;
      gg.noalias() += wg * grad.transpose();
      g_a += wg * ja;
      g_b += wg * jb;
      g_r += wg * r;
      aa += w * ja * ja;
      ab_ += w * ja * jb;
      bb += w * jb * jb;
      ra += w * r * ja;
      rb += w * r * jb;
      any = true;
    }
    if (!any) continue;
    H->topLeftCorner<6, 6>().noalias() += d_u_d_xi.transpose() * gg * d_u_d_xi;
    H->block<6, 1>(0, 6).noalias() += d_u_d_xi.transpose() * g_a;
    H->block<6, 1>(0, 7).noalias() += d_u_d_xi.transpose() * g_b;
    (*H)(6, 6) += aa;
    (*H)(6, 7) += ab_;
    (*H)(7, 7) += bb;
    g->head<6>().noalias() += d_u_d_xi.transpose() * g_r;
    (*g)(6) += ra;
    (*g)(7) += rb;
  }
  *H = H->selfadjointView<Eigen::Upper>();
  if (!options_.estimate_a) (*H)(6, 6) = 1.0;
  if (!options_.estimate_b) (*H)(7, 7) = 1.0;
  return energy;
}

TrackingResult CoarseTracker::Track(const ImagePyramid& current, const SE3& T_cur_ref_init,
                                    const AffineBrightness& brightness_init, int coarsest_level) const {
  TrackWorkspace workspace;
  return Track(current, T_cur_ref_init, brightness_init, coarsest_level, &workspace);
}

TrackingResult CoarseTracker::Track(const ImagePyramid& current, const SE3& T_cur_ref_init,
                                    const AffineBrightness& brightness_init, int coarsest_level,
                                    TrackWorkspace* workspace) const {
  TrackingResult result;
  result.T_cur_ref = T_cur_ref_init;
  result.brightness = brightness_init;
  if (levels_.empty()) return result;
  const int num_levels = std::min({static_cast<int>(levels_.size()), current.num_levels(), kMaxTrackerLevels});
  SE3 T = T_cur_ref_init;
  AffineBrightness ab = brightness_init;
  const double wp = options_.brightness_prior;
  const TrackerLevelProblem::Prior add_prior = [&](const AffineBrightness& x, double* E,
                                                   Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g) {
    if (wp <= 0.0) return;
    const double da = x.a - brightness_init.a, db = x.b - brightness_init.b;
    *E += wp * (da * da + db * db);
    (*H)(6, 6) += wp;
    (*H)(7, 7) += wp;
    (*g)(6) += wp * da;
    (*g)(7) += wp * db;
  };
  Eigen::Matrix<double, 8, 8> H;
  Eigen::Matrix<double, 8, 1> g;
  int n = 0, n_out = 0;
  double cutoff = options_.outlier_cutoff;
  const int first_level = coarsest_level < 0 ? num_levels - 1 : std::min(coarsest_level, num_levels - 1);
  for (int level = first_level; level >= 0; --level) {
    cutoff = options_.outlier_cutoff;
    double E = Linearize(current, level, T, ab, cutoff, &H, &g, &n, &n_out);
    for (int tries = 0; tries < 3 && n > 0 && n_out > options_.max_outlier_fraction * n; ++tries) {
      cutoff *= 2.0;
      E = Linearize(current, level, T, ab, cutoff, &H, &g, &n, &n_out);
    }
    add_prior(ab, &E, &H, &g);
    const int max_it = level < static_cast<int>(options_.max_iterations.size())
                           ? options_.max_iterations[level] : options_.max_iterations.back();
    if (n >= 6) {
      TrackerLevelProblem problem(*this, current, level, cutoff, add_prior, {T, ab, H, g, E, n, n_out},
                                  &workspace->rhs);
      TrustRegionMinimizer(TrackerTrustRegionOptions(options_, max_it))
          .Minimize(&problem, &workspace->trust_region, &workspace->summary);
      result.iterations += static_cast<int>(workspace->summary.iterations.size());
      const TrackerLevelProblem::State& st = problem.state();
      T = st.T;
      ab = st.ab;
      H = st.H;
      g = st.g;
      E = st.E;
      n = st.n;
      n_out = st.n_out;
    }
    result.level_rmse[level] = n > 0 ? std::sqrt(E / n) : 0.0;
  }
  result.T_cur_ref = T;
  result.brightness = ab;
  result.num_residuals = n;
  result.num_outliers = n_out;
  result.inlier_fraction = n > 0 ? 1.0 - static_cast<double>(n_out) / n : 0.0;
  result.rmse = num_levels > 0 ? result.level_rmse[0] : 0.0;
  // Pose information: Schur complement of the brightness block.
  const Eigen::Matrix<double, 6, 6> Hpp = H.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 2> Hpb = H.topRightCorner<6, 2>();
  const Eigen::Matrix2d Hbb = H.bottomRightCorner<2, 2>();
  // In the tracker's internal left tangent; the result holds only the graph convention.
  const Matrix6d information_left = (Hpp - Hpb * Hbb.ldlt().solve(Hpb.transpose())) /
                                    (options_.photometric_sigma * options_.photometric_sigma);
  result.information_right = InformationRightOfCurRef(T, information_left);
  result.information_ref_cur = InformationRightOfRefCur(T, information_left);
  // Flow statistics on level 0.
  const Level& l0 = levels_[0];
  double sf = 0, st = 0, sr = 0;
  int nf = 0;
  const SE3 T_trans(SO3(), T.translation()), T_rot(T.rotation(), Eigen::Vector3d::Zero());
  for (const LevelPoint& p : l0.points) {
    Eigen::Vector2d uf, ut, ur;
    if (!ProjectReferencePoint(l0.camera, T, p.ray, p.idepth, &uf) ||
        !ProjectReferencePoint(l0.camera, T_trans, p.ray, p.idepth, &ut) ||
        !ProjectReferencePoint(l0.camera, T_rot, p.ray, p.idepth, &ur)) {
      continue;
    }
    sf += (uf - p.pixel).squaredNorm();
    st += (ut - p.pixel).squaredNorm();
    sr += (ur - p.pixel).squaredNorm();
    ++nf;
  }
  if (nf > 0) {
    result.flow_full = std::sqrt(sf / nf);
    result.flow_translation = std::sqrt(st / nf);
    result.flow_rotation = std::sqrt(sr / nf);
  }
  if (n < options_.min_residuals) {
    result.status = TrackingStatus::kTooFewPoints;
  } else if (!T.translation().allFinite() || result.rmse > options_.max_rmse ||
             result.inlier_fraction < options_.min_inlier_fraction ||
             std::abs(ab.a) > options_.max_abs_log_gain) {
    result.status = TrackingStatus::kDiverged;
  } else {
    result.status = TrackingStatus::kOk;
  }
  return result;
}

}  // namespace dvio
