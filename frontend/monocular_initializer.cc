// Monocular two-view direct initialization with Schur-eliminated inverse depths (after
// DSO's CoarseInitializer; see monocular_initializer.h).
#include "dvio/frontend/monocular_initializer.h"

#include <Eigen/Cholesky>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define DVIO_INITIALIZER_AVX2 1
#else
#define DVIO_INITIALIZER_AVX2 0
#endif
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "dvio/frontend/cpu_features.h"

namespace dvio {

bool MonocularInitializer::SetFirstFrame(const ImagePyramid& first, const PinholeCamera& camera) {
  state_ = State::kNoFirstFrame;
  first_ = first;
  camera_ = camera;
  points_.clear();
  level_cache_.clear();
  poses_.clear();
  brightnesses_.clear();
  T_cur_first_ = SE3();
  brightness_ = {};
  snapped_at_ = -1;
  views_.clear();
  recheck_note_.clear();
  view_stride_ = 1;
  views_skipped_ = 0;
  const int border = (kPatternRadius + 2) << std::max(0, options_.num_levels - 1);
  for (const SelectedPixel& p : selector_.Select(first, options_.num_points)) {
    if (p.x < border || p.y < border || p.x >= camera.width() - border || p.y >= camera.height() - border) continue;
    Point pt;
    pt.pixel = Eigen::Vector2d(p.x, p.y);
    points_.push_back(pt);
  }
  if (points_.size() < 100) {
    message_ = "too few gradient pixels in the first frame (" + std::to_string(points_.size()) + ")";
    return false;
  }
  // Nearest candidates in the image (brute force: once per first frame, ~1500 points).
  const size_t k_nn = static_cast<size_t>(std::clamp(options_.num_neighbours, 0, static_cast<int>(points_.size()) - 1));
  std::vector<std::pair<double, int>> d(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) {
    for (size_t j = 0; j < points_.size(); ++j) {
      d[j] = {j == i ? 1e300 : (points_[j].pixel - points_[i].pixel).squaredNorm(), static_cast<int>(j)};
    }
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k_nn), d.end());
    points_[i].neighbours.clear();
    for (size_t k = 0; k < k_nn; ++k) points_[i].neighbours.push_back(d[k].second);
  }
  reg_ = {false, std::vector<double>(points_.size(), 1.0)};
  BuildLevelCache();
  state_ = State::kNeedMore;
  message_ = "waiting for parallax";
  return true;
}

namespace {

// Frame 0's point and pattern geometry at one level (Evaluate's reference side).
Eigen::Vector2d ReferencePixel(const Eigen::Vector2d& pixel, double s) {
  return {(pixel.x() + 0.5) * s - 0.5, (pixel.y() + 0.5) * s - 0.5};
}

Eigen::Vector3d ReferenceRay(const PinholeCamera& cam, const Eigen::Vector2d& u_ref) {
  return {(u_ref.x() - cam.cx()) / cam.fx(), (u_ref.y() - cam.cy()) / cam.fy(), 1.0};
}

float ReferenceIntensity(const PyramidLevel& ref, const Eigen::Vector2d& u_ref, int kk) {
  const float ox = static_cast<float>(kResidualPattern[kk][0]), oy = static_cast<float>(kResidualPattern[kk][1]);
  return ref.InterpolateIntensity(static_cast<float>(u_ref.x()) + ox, static_cast<float>(u_ref.y()) + oy);
}

// (I, dI/dx, dI/dy) at the 8 pattern pixels around u, PyramidLevel::Interpolate's
// operations (the four weights, then w00 p00 + w10 p10 + w01 p01 + w11 p11 per channel in
// that order) with the three channels in one 4-float register (the fourth lane, the next
// pixel's I, is ignored). The caller's Inside(u, kPatternRadius + 1) keeps every read inside.
void InterpolatePattern(const PyramidLevel& level, const Eigen::Vector2d& u, float out[kPatternSize][4]) {
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "PyramidLevel::data is packed (I, gx, gy)");
  const int width = level.width;
  const float* data = level.data[0].data();
  const float ux = static_cast<float>(u.x()), uy = static_cast<float>(u.y());
  for (int kk = 0; kk < kPatternSize; ++kk) {
    const float x = ux + static_cast<float>(kResidualPattern[kk][0]);
    const float y = uy + static_cast<float>(kResidualPattern[kk][1]);
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const float* p = data + 3 * (static_cast<ptrdiff_t>(iy) * width + ix);
    const float* q = p + 3 * static_cast<ptrdiff_t>(width);
#if defined(__SSE__)
    __m128 v = _mm_mul_ps(_mm_set1_ps((1 - dx) * (1 - dy)), _mm_loadu_ps(p));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps(dx * (1 - dy)), _mm_loadu_ps(p + 3)));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps((1 - dx) * dy), _mm_loadu_ps(q)));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps(dx * dy), _mm_loadu_ps(q + 3)));
    _mm_store_ps(out[kk], v);
#else
    const float w00 = (1 - dx) * (1 - dy), w10 = dx * (1 - dy), w01 = (1 - dx) * dy, w11 = dx * dy;
    for (int c = 0; c < 3; ++c) out[kk][c] = w00 * p[c] + w10 * p[3 + c] + w01 * q[c] + w11 * q[3 + c];
#endif
  }
}

// H += w J J^T with the upper triangle's elements computed as Eigen's selfadjoint rank-1
// update computes them (column i: H(j, i) += (w J_i) J_j, j <= i), so the same bits there.
// Whole columns (packet operations): the strict lower triangle, which the rank update left
// alone, is overwritten from the upper one at the end of Evaluate.
void RankUpdateUpper(const Eigen::Matrix<double, 8, 1>& J, double w, Eigen::Matrix<double, 8, 8>* H) {
  for (int i = 0; i < 8; ++i) H->col(i) += (w * J[i]) * J;
}

#if DVIO_INITIALIZER_AVX2
// One point's m residuals (J[k], w[k], w[k] r[k], w[k] j_rho[k]) added in residual order:
// H(j, i) += (w J_i) J_j for the upper triangle (column i, rows 0-3 for i < 4, rows 0-7
// otherwise; H column major), g += (w r) J, h_xr += (w j_rho) J, each element as
// RankUpdateUpper and Eigen's scaled vector additions compute it (the scalar product, then
// the lane product and sum; no FMA). H, g and h_xr stay in registers over the residuals.
__attribute__((target("avx2"))) void AccumulatePointAvx2(const double (*J)[8], const double* w, const double* wr,
                                                         const double* wj, int m, double* H, double* g,
                                                         double* h_xr) {
  __m256d c0 = _mm256_loadu_pd(H), c1 = _mm256_loadu_pd(H + 8), c2 = _mm256_loadu_pd(H + 16),
          c3 = _mm256_loadu_pd(H + 24);
  __m256d c4a = _mm256_loadu_pd(H + 32), c4b = _mm256_loadu_pd(H + 36), c5a = _mm256_loadu_pd(H + 40),
          c5b = _mm256_loadu_pd(H + 44), c6a = _mm256_loadu_pd(H + 48), c6b = _mm256_loadu_pd(H + 52),
          c7a = _mm256_loadu_pd(H + 56), c7b = _mm256_loadu_pd(H + 60);
  __m256d ga = _mm256_loadu_pd(g), gb = _mm256_loadu_pd(g + 4), xa = _mm256_loadu_pd(h_xr),
          xb = _mm256_loadu_pd(h_xr + 4);
  for (int k = 0; k < m; ++k) {
    const double* j = J[k];
    const __m256d lo = _mm256_loadu_pd(j), hi = _mm256_loadu_pd(j + 4);
    const double wk = w[k];
    c0 = _mm256_add_pd(c0, _mm256_mul_pd(_mm256_set1_pd(wk * j[0]), lo));
    c1 = _mm256_add_pd(c1, _mm256_mul_pd(_mm256_set1_pd(wk * j[1]), lo));
    c2 = _mm256_add_pd(c2, _mm256_mul_pd(_mm256_set1_pd(wk * j[2]), lo));
    c3 = _mm256_add_pd(c3, _mm256_mul_pd(_mm256_set1_pd(wk * j[3]), lo));
    const __m256d s4 = _mm256_set1_pd(wk * j[4]), s5 = _mm256_set1_pd(wk * j[5]);
    const __m256d s6 = _mm256_set1_pd(wk * j[6]), s7 = _mm256_set1_pd(wk * j[7]);
    c4a = _mm256_add_pd(c4a, _mm256_mul_pd(s4, lo));
    c4b = _mm256_add_pd(c4b, _mm256_mul_pd(s4, hi));
    c5a = _mm256_add_pd(c5a, _mm256_mul_pd(s5, lo));
    c5b = _mm256_add_pd(c5b, _mm256_mul_pd(s5, hi));
    c6a = _mm256_add_pd(c6a, _mm256_mul_pd(s6, lo));
    c6b = _mm256_add_pd(c6b, _mm256_mul_pd(s6, hi));
    c7a = _mm256_add_pd(c7a, _mm256_mul_pd(s7, lo));
    c7b = _mm256_add_pd(c7b, _mm256_mul_pd(s7, hi));
    const __m256d sg = _mm256_set1_pd(wr[k]), sx = _mm256_set1_pd(wj[k]);
    ga = _mm256_add_pd(ga, _mm256_mul_pd(sg, lo));
    gb = _mm256_add_pd(gb, _mm256_mul_pd(sg, hi));
    xa = _mm256_add_pd(xa, _mm256_mul_pd(sx, lo));
    xb = _mm256_add_pd(xb, _mm256_mul_pd(sx, hi));
  }
  _mm256_storeu_pd(H, c0);
  _mm256_storeu_pd(H + 8, c1);
  _mm256_storeu_pd(H + 16, c2);
  _mm256_storeu_pd(H + 24, c3);
  _mm256_storeu_pd(H + 32, c4a);
  _mm256_storeu_pd(H + 36, c4b);
  _mm256_storeu_pd(H + 40, c5a);
  _mm256_storeu_pd(H + 44, c5b);
  _mm256_storeu_pd(H + 48, c6a);
  _mm256_storeu_pd(H + 52, c6b);
  _mm256_storeu_pd(H + 56, c7a);
  _mm256_storeu_pd(H + 60, c7b);
  _mm256_storeu_pd(g, ga);
  _mm256_storeu_pd(g + 4, gb);
  _mm256_storeu_pd(h_xr, xa);
  _mm256_storeu_pd(h_xr + 4, xb);
}

// SolveDamped's Schur update over all points in point order: S(r, c) -= (a_r a_c) / h for
// the lower triangle (column c, rows 0-7 for c < 4, rows 4-7 otherwise; the strict upper
// triangle's lanes are overwritten by the mirror afterwards) and bs -= a (rhs_r / h), each
// element as the scalar loop computes it (the product, then the division; no reciprocal).
// a: np vectors of 8 (H_xr), h: the damped H_rr, rhs_r: the inverse depths' right-hand side.
__attribute__((target("avx2"))) void SchurLowerAvx2(const double* a, const double* h, const double* rhs_r, size_t np,
                                                    double* S, double* bs) {
  __m256d s0a = _mm256_loadu_pd(S), s0b = _mm256_loadu_pd(S + 4), s1a = _mm256_loadu_pd(S + 8),
          s1b = _mm256_loadu_pd(S + 12), s2a = _mm256_loadu_pd(S + 16), s2b = _mm256_loadu_pd(S + 20),
          s3a = _mm256_loadu_pd(S + 24), s3b = _mm256_loadu_pd(S + 28);
  __m256d s4b = _mm256_loadu_pd(S + 36), s5b = _mm256_loadu_pd(S + 44), s6b = _mm256_loadu_pd(S + 52),
          s7b = _mm256_loadu_pd(S + 60);
  __m256d ba = _mm256_loadu_pd(bs), bb = _mm256_loadu_pd(bs + 4);
  for (size_t i = 0; i < np; ++i) {
    const double* ai = a + 8 * i;
    const __m256d lo = _mm256_loadu_pd(ai), hi = _mm256_loadu_pd(ai + 4), hh = _mm256_set1_pd(h[i]);
    __m256d c = _mm256_set1_pd(ai[0]);
    s0a = _mm256_sub_pd(s0a, _mm256_div_pd(_mm256_mul_pd(lo, c), hh));
    s0b = _mm256_sub_pd(s0b, _mm256_div_pd(_mm256_mul_pd(hi, c), hh));
    c = _mm256_set1_pd(ai[1]);
    s1a = _mm256_sub_pd(s1a, _mm256_div_pd(_mm256_mul_pd(lo, c), hh));
    s1b = _mm256_sub_pd(s1b, _mm256_div_pd(_mm256_mul_pd(hi, c), hh));
    c = _mm256_set1_pd(ai[2]);
    s2a = _mm256_sub_pd(s2a, _mm256_div_pd(_mm256_mul_pd(lo, c), hh));
    s2b = _mm256_sub_pd(s2b, _mm256_div_pd(_mm256_mul_pd(hi, c), hh));
    c = _mm256_set1_pd(ai[3]);
    s3a = _mm256_sub_pd(s3a, _mm256_div_pd(_mm256_mul_pd(lo, c), hh));
    s3b = _mm256_sub_pd(s3b, _mm256_div_pd(_mm256_mul_pd(hi, c), hh));
    s4b = _mm256_sub_pd(s4b, _mm256_div_pd(_mm256_mul_pd(hi, _mm256_set1_pd(ai[4])), hh));
    s5b = _mm256_sub_pd(s5b, _mm256_div_pd(_mm256_mul_pd(hi, _mm256_set1_pd(ai[5])), hh));
    s6b = _mm256_sub_pd(s6b, _mm256_div_pd(_mm256_mul_pd(hi, _mm256_set1_pd(ai[6])), hh));
    s7b = _mm256_sub_pd(s7b, _mm256_div_pd(_mm256_mul_pd(hi, _mm256_set1_pd(ai[7])), hh));
    const __m256d t = _mm256_set1_pd(rhs_r[i] / h[i]);
    ba = _mm256_sub_pd(ba, _mm256_mul_pd(lo, t));
    bb = _mm256_sub_pd(bb, _mm256_mul_pd(hi, t));
  }
  _mm256_storeu_pd(S, s0a);
  _mm256_storeu_pd(S + 4, s0b);
  _mm256_storeu_pd(S + 8, s1a);
  _mm256_storeu_pd(S + 12, s1b);
  _mm256_storeu_pd(S + 16, s2a);
  _mm256_storeu_pd(S + 20, s2b);
  _mm256_storeu_pd(S + 24, s3a);
  _mm256_storeu_pd(S + 28, s3b);
  _mm256_storeu_pd(S + 36, s4b);
  _mm256_storeu_pd(S + 44, s5b);
  _mm256_storeu_pd(S + 52, s6b);
  _mm256_storeu_pd(S + 60, s7b);
  _mm256_storeu_pd(bs, ba);
  _mm256_storeu_pd(bs + 4, bb);
}

// Evaluate's first pass over one point's residuals (cached path) with the residuals as
// lanes, two groups of four doubles: r = I - (ea Iref + b), |r|, the outlier test |r| >
// cutoff, the Huber weight and energy, j_rho = gx d_rho_x + gy d_rho_y, w j_rho j_rho,
// w r j_rho, w r, w j_rho and (with jac) J_0..5 = gx D(0, j) + gy D(1, j): each lane the
// scalar loop's operations in its order (products of two terms commute exactly; blends
// replace its branches; no FMA), so every term has the scalar loop's bits.
struct ResidualTerms {
  alignas(32) double e[kPatternSize], wjj[kPatternSize], wrj[kPatternSize];
  alignas(32) double w[kPatternSize], wr[kPatternSize], wj[kPatternSize];
  alignas(32) double J[6][kPatternSize];  // J[j][residual]
  int outliers = 0;                       // bit kk: residual kk above the cutoff
};
static_assert(kPatternSize == 8, "ResidualTermsAvx2 works on two groups of four residuals");

__attribute__((target("avx2"))) void ResidualTermsAvx2(const float (*samples)[4], const float* iref, double ea,
                                                       double b, double k, double cutoff, const double* d_rho,
                                                       const double* D, bool jac, ResidualTerms* t) {
  const __m256d v_ea = _mm256_set1_pd(ea), v_b = _mm256_set1_pd(b), v_k = _mm256_set1_pd(k);
  const __m256d v_cut = _mm256_set1_pd(cutoff), v_one = _mm256_set1_pd(1.0), v_two = _mm256_set1_pd(2.0);
  const __m256d sign = _mm256_set1_pd(-0.0);
  const __m256d dr0 = _mm256_set1_pd(d_rho[0]), dr1 = _mm256_set1_pd(d_rho[1]);
  int outliers = 0;
  for (int h = 0; h < 2; ++h) {
    // Rows (I, gx, gy, -) of residuals 4h .. 4h + 3, transposed to I, gx, gy across them.
    __m128 s0 = _mm_load_ps(samples[4 * h]), s1 = _mm_load_ps(samples[4 * h + 1]);
    __m128 s2 = _mm_load_ps(samples[4 * h + 2]), s3 = _mm_load_ps(samples[4 * h + 3]);
    _MM_TRANSPOSE4_PS(s0, s1, s2, s3);
    const __m256d I = _mm256_cvtps_pd(s0), gx = _mm256_cvtps_pd(s1), gy = _mm256_cvtps_pd(s2);
    const __m256d Ir = _mm256_cvtps_pd(_mm_loadu_ps(iref + 4 * h));
    const __m256d r = _mm256_sub_pd(I, _mm256_add_pd(_mm256_mul_pd(v_ea, Ir), v_b));
    const __m256d ar = _mm256_andnot_pd(sign, r);
    outliers |= _mm256_movemask_pd(_mm256_cmp_pd(ar, v_cut, _CMP_GT_OQ)) << (4 * h);
    const __m256d le = _mm256_cmp_pd(ar, v_k, _CMP_LE_OQ);
    const __m256d w = _mm256_blendv_pd(_mm256_div_pd(v_k, ar), v_one, le);
    const __m256d e = _mm256_blendv_pd(_mm256_mul_pd(v_k, _mm256_sub_pd(_mm256_mul_pd(v_two, ar), v_k)),
                                       _mm256_mul_pd(r, r), le);
    const __m256d j_rho = _mm256_add_pd(_mm256_mul_pd(gx, dr0), _mm256_mul_pd(gy, dr1));
    const __m256d wj = _mm256_mul_pd(w, j_rho), wr = _mm256_mul_pd(w, r);
    _mm256_store_pd(t->e + 4 * h, e);
    _mm256_store_pd(t->w + 4 * h, w);
    _mm256_store_pd(t->wj + 4 * h, wj);
    _mm256_store_pd(t->wr + 4 * h, wr);
    _mm256_store_pd(t->wjj + 4 * h, _mm256_mul_pd(wj, j_rho));
    _mm256_store_pd(t->wrj + 4 * h, _mm256_mul_pd(wr, j_rho));
    if (jac) {
      for (int j = 0; j < 6; ++j) {
        const __m256d Jj = _mm256_add_pd(_mm256_mul_pd(gx, _mm256_set1_pd(D[2 * j])),
                                         _mm256_mul_pd(gy, _mm256_set1_pd(D[2 * j + 1])));
        _mm256_store_pd(t->J[j] + 4 * h, Jj);
      }
    }
  }
  t->outliers = outliers;
}
#endif

}  // namespace

void MonocularInitializer::BuildLevelCache() {
  level_cache_.clear();
  if (!options_.cached_evaluate) return;
  // SetFirstFrame's border keeps every pattern pixel inside these levels.
  const int levels = std::min(options_.num_levels, first_.num_levels());
  level_cache_.resize(static_cast<size_t>(std::max(levels, 0)));
  for (int level = 0; level < levels; ++level) {
    const PinholeCamera cam = camera_.AtLevel(level);
    const PyramidLevel& ref = first_.level(level);
    const double s = std::ldexp(1.0, -level);
    LevelCache& c = level_cache_[static_cast<size_t>(level)];
    c.rays.resize(points_.size());
    c.intensities.resize(points_.size() * kPatternSize);
    for (size_t i = 0; i < points_.size(); ++i) {
      const Eigen::Vector2d u_ref = ReferencePixel(points_[i].pixel, s);
      c.rays[i] = ReferenceRay(cam, u_ref);
      for (int kk = 0; kk < kPatternSize; ++kk) c.intensities[i * kPatternSize + kk] = ReferenceIntensity(ref, u_ref, kk);
    }
  }
}

double MonocularInitializer::Evaluate(const ImagePyramid& frame, int level, const SE3& T,
                                      const AffineBrightness& ab, const std::vector<double>& idepths,
                                      Eigen::Matrix<double, 8, 8>* H_xx, Eigen::Matrix<double, 8, 1>* g_x,
                                      std::vector<Eigen::Matrix<double, 8, 1>>* H_xr,
                                      std::vector<double>* H_rr, std::vector<double>* g_r, int* n,
                                      int* n_out, double* prior_energy, bool* alpha_on,
                                      const DepthRegularizer& reg) {
  const PinholeCamera cam = camera_.AtLevel(level);
  const PyramidLevel& cur = frame.level(level);
  const PyramidLevel& ref = first_.level(level);
  const double s = std::ldexp(1.0, -level), ea = std::exp(ab.a), k = options_.huber_threshold;
  const double cutoff = options_.outlier_cutoff;
  const LevelCache* cache =
      level < static_cast<int>(level_cache_.size()) && options_.cached_evaluate ? &level_cache_[static_cast<size_t>(level)] : nullptr;
#if DVIO_INITIALIZER_AVX2
  const bool residual_lanes = cache && options_.avx2_accumulate && CpuHasAvx2();
  const bool lanes = residual_lanes && H_xx;
#else
  const bool residual_lanes = false, lanes = false;
#endif
  alignas(32) double lane_J[kPatternSize][8];
  double lane_w[kPatternSize], lane_wr[kPatternSize], lane_wj[kPatternSize];
  if (H_xx) {
    H_xx->setZero();
    g_x->setZero();
    H_xr->assign(points_.size(), Eigen::Matrix<double, 8, 1>::Zero());
    H_rr->assign(points_.size(), 0.0);
    g_r->assign(points_.size(), 0.0);
  }
  // The counts and sums in locals, stored at the end (through the pointers and members they
  // were chains of loads and stores the compiler could not keep in registers: the double
  // member and H_rr / g_r might alias); the same additions in the same order.
  int count = 0, count_out = 0;
  EvalStats stats;
  eval_ = {};
  double energy = 0.0;
  // Alpha regularizer (DSO CoarseInitializer): alpha_weight * n |t|^2, on while below its
  // cap; while on, it also pulls every inverse depth to 1 (gradient and curvature only, as
  // DSO does: the energy and the switch depend on the translation alone). The inverse-depth
  // priors: AddDepthPrior.
  const double npts = static_cast<double>(points_.size());
  const double wa = options_.alpha_weight, t2 = T.translation().squaredNorm();
  *alpha_on = wa > 0.0 && wa * t2 <= options_.alpha_cap;  // alpha_weight <= 0: disabled
  *prior_energy = *alpha_on ? wa * npts * t2 : (wa > 0.0 ? options_.alpha_cap * npts : 0.0);
  if (*alpha_on && H_xx) {
    for (int d = 3; d < 6; ++d) {
      (*H_xx)(d, d) += wa * npts;
      (*g_x)(d) += wa * npts * T.translation()[d - 3];
    }
  }
  for (size_t i = 0; i < points_.size(); ++i) {
    Point& p = points_[i];
    const double rho = idepths[i];
    double g_prior = 0.0, h_prior = 0.0;
    AddDepthPrior(reg, i, *alpha_on, rho, prior_energy, &g_prior, &h_prior);
    // This point's H_rr and g_r (from 0, as assigned above), stored after its residuals.
    double h_rr = 0.0, g_rho = 0.0;
    if (H_xx) {
      h_rr += h_prior;
      g_rho += g_prior;
    }
    const Eigen::Vector2d u_ref = ReferencePixel(p.pixel, s);
    const Eigen::Vector3d ray = cache ? cache->rays[i] : ReferenceRay(cam, u_ref);
    const float* iref_cached = cache ? &cache->intensities[i * kPatternSize] : nullptr;
    Eigen::Vector2d u;
    Matrix26 d_u_d_xi;
    Eigen::Vector2d d_u_d_rho;
    double e_point = 0.0;
    int n_point = 0;
    double h_data = 0.0;
    const bool ok = ProjectReferencePoint(cam, T, ray, rho, &u, &d_u_d_xi, &d_u_d_rho) &&
                    cur.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), kPatternRadius + 1.0f);
    if (!ok) {
      // Out of view: a constant penalty keeps the energy comparable between iterations.
      energy += kPatternSize * cutoff * cutoff;
      count += kPatternSize;
      count_out += kPatternSize;
      if (level == 0) p.hessian = p.energy = p.residuals = 0;  // no stale statistics (points())
      if (H_xx) {
        (*H_rr)[i] = h_rr;
        (*g_r)[i] = g_rho;
      }
      continue;
    }
    alignas(16) float samples[kPatternSize][4];
    int lane_count = 0;
    if (cache) InterpolatePattern(cur, u, samples);
    // Two passes over the pattern: the first computes each residual's terms (and the
    // Jacobian's contributions to H, g and H_xr, in residual order), the second adds the
    // scalar sums in residual order. The same operations in the same order as one pass;
    // split, the sums' chains stay in registers instead of being stored and reloaded per
    // residual (the one-pass loop kept them in memory: ~40 % of Evaluate's samples sat on
    // those reloads).
    bool outlier[kPatternSize];
    double e_k[kPatternSize], wjj_k[kPatternSize], wrj_k[kPatternSize];
#if DVIO_INITIALIZER_AVX2
    if (residual_lanes) {  // the first pass as lanes (ResidualTermsAvx2), the same terms
      ResidualTerms t;
      ResidualTermsAvx2(samples, iref_cached, ea, ab.b, k, cutoff, d_u_d_rho.data(), d_u_d_xi.data(), H_xx != nullptr,
                        &t);
      for (int kk = 0; kk < kPatternSize; ++kk) {
        outlier[kk] = (t.outliers >> kk) & 1;
        if (outlier[kk]) continue;
        e_k[kk] = t.e[kk];
        wjj_k[kk] = t.wjj[kk];
        wrj_k[kk] = t.wrj[kk];
        if (lanes) {  // added after the point's residuals, in this order (AccumulatePointAvx2)
          for (int j = 0; j < 6; ++j) lane_J[lane_count][j] = t.J[j][kk];
          lane_J[lane_count][6] = -ea * iref_cached[kk];
          lane_J[lane_count][7] = -1.0;
          lane_w[lane_count] = t.w[kk];
          lane_wr[lane_count] = t.wr[kk];
          lane_wj[lane_count] = t.wj[kk];
          ++lane_count;
        }
      }
    }
#endif
    for (int kk = 0; kk < kPatternSize && !residual_lanes; ++kk) {
      const float ox = static_cast<float>(kResidualPattern[kk][0]), oy = static_cast<float>(kResidualPattern[kk][1]);
      const float Iref = iref_cached ? iref_cached[kk] : ReferenceIntensity(ref, u_ref, kk);
      // (I, dI/dx, dI/dy) as three floats: a Vector3f built from the samples went through the
      // stack and its (gx, gy) half was reloaded as one 8-byte load across the 4-byte stores,
      // which store forwarding cannot serve (perf: 16 % of Evaluate's samples on that load).
      float c0, c1, c2;
      if (cache) {
        c0 = samples[kk][0];
        c1 = samples[kk][1];
        c2 = samples[kk][2];
      } else {
        const Eigen::Vector3f c = cur.Interpolate(static_cast<float>(u.x()) + ox, static_cast<float>(u.y()) + oy);
        c0 = c[0];
        c1 = c[1];
        c2 = c[2];
      }
      const double r = c0 - (ea * Iref + ab.b);
      const double ar = std::abs(r);
      outlier[kk] = ar > cutoff;
      if (outlier[kk]) continue;
      const double w = ar <= k ? 1.0 : k / ar;
      e_k[kk] = ar <= k ? r * r : k * (2 * ar - k);
      const Eigen::RowVector2d grad(c1, c2);
      const double j_rho = grad * d_u_d_rho;
      wjj_k[kk] = w * j_rho * j_rho;
      wrj_k[kk] = w * r * j_rho;
      if (H_xx) {
        Eigen::Matrix<double, 8, 1> J;
        J.head<6>() = (grad * d_u_d_xi).transpose();
        J[6] = -ea * Iref;
        J[7] = -1.0;
        // (The AVX2 accumulation, lanes, comes with the lane pass above: here H is updated per
        // residual.)
        if (cache) {
          RankUpdateUpper(J, w, H_xx);
        } else {
          H_xx->selfadjointView<Eigen::Upper>().rankUpdate(J, w);
        }
        *g_x += (w * r) * J;
        (*H_xr)[i] += (w * j_rho) * J;
      }
    }
    count += kPatternSize;
    n_point += kPatternSize;
    stats.in_view += kPatternSize;
    for (int kk = 0; kk < kPatternSize; ++kk) {
      if (outlier[kk]) {
        ++count_out;
        energy += cutoff * cutoff;
        e_point += cutoff * cutoff;
        continue;
      }
      ++stats.inliers;
      stats.inlier_energy += e_k[kk];
      energy += e_k[kk];
      e_point += e_k[kk];
      h_data += wjj_k[kk];
      if (H_xx) {
        h_rr += wjj_k[kk];
        g_rho += wrj_k[kk];
      }
    }
    if (H_xx) {
      (*H_rr)[i] = h_rr;
      (*g_r)[i] = g_rho;
    }
#if DVIO_INITIALIZER_AVX2
    if (lane_count > 0) {
      AccumulatePointAvx2(lane_J, lane_w, lane_wr, lane_wj, lane_count, H_xx->data(), g_x->data(), (*H_xr)[i].data());
    }
#endif
    if (level == 0) {
      p.hessian = h_data;
      p.energy = e_point;
      p.residuals = n_point;
    }
  }
  *n = count;
  *n_out = count_out;
  eval_ = stats;
  if (H_xx) {
    // The rank updates filled the upper triangle; the prior sat on the diagonal.
    *H_xx = H_xx->selfadjointView<Eigen::Upper>();
  }
  return energy + *prior_energy;
}

void MonocularInitializer::AddDepthPrior(const DepthRegularizer& reg, size_t i, bool alpha_on, double rho,
                                         double* e, double* g, double* h) const {
  // Energy: the weak prior only (the alpha part's depth pull is gradient and curvature only).
  const bool coupled = reg.coupled && !alpha_on;
  const double w = coupled ? options_.coupling_weight : options_.idepth_prior_weight;
  const double target = coupled ? reg.target[i] : 1.0;
  const double w_h = w + (alpha_on ? options_.alpha_weight : 0.0);
  *e += w * (rho - target) * (rho - target);
  *g += w_h * (rho - target);
  *h += w_h;
}

void MonocularInitializer::UpdateRegularizer(const std::vector<double>& idepths, DepthRegularizer* reg) const {
  const double rw = options_.neighbour_weight;
  const std::vector<double> old = reg->target;
  std::vector<double> nn;
  for (size_t i = 0; i < points_.size(); ++i) {
    nn.clear();
    for (int j : points_[i].neighbours) nn.push_back(old[static_cast<size_t>(j)]);
    if (nn.size() < 3) {
      reg->target[i] = idepths[i];
      continue;
    }
    std::nth_element(nn.begin(), nn.begin() + static_cast<std::ptrdiff_t>(nn.size() / 2), nn.end());
    reg->target[i] = (1.0 - rw) * idepths[i] + rw * nn[nn.size() / 2];
  }
}

TrustRegionOptions InitializerTrustRegionOptions(const MonocularInitializerOptions& options) {
  TrustRegionOptions o = MultiplicativeLmOptions({.max_iterations = options.iterations_per_level,
                                                  .initial_lambda = options.lambda_initial,
                                                  .lambda_decrease = options.lambda_decrease,
                                                  .lambda_increase = options.lambda_increase,
                                                  .min_lambda = options.lambda_min,
                                                  .max_lambda = options.lambda_max});
  o.step_norm_tolerance = options.convergence_step;
  return o;
}

// One pyramid level of the initializer as a trust-region problem over [dtheta, dp, a, b,
// idepth_1..n] (frontend left increment of T_cur_first; inverse depths clamped to
// [min_idepth, max_idepth] after the step). The linear solve eliminates the inverse depths
// by a Schur complement (their block of H is diagonal); a candidate's system is computed
// with its energy and kept, so an accepted step costs no extra Evaluate.
class MonocularInitializerProblem final : public TrustRegionProblem {
 public:
  using Matrix8d = Eigen::Matrix<double, 8, 8>;
  using Vector8d = Eigen::Matrix<double, 8, 1>;
  struct State {
    SE3 T;
    AffineBrightness ab;
    std::vector<double> idepths;
    Matrix8d H;
    Vector8d g;
    std::vector<Vector8d> H_xr;
    std::vector<double> H_rr, g_r;
    double E = 0.0, prior = 0.0;
    int n = 0, n_out = 0;
    bool alpha_on = true;
  };
  MonocularInitializerProblem(MonocularInitializer* init, const ImagePyramid& frame, int level, State* state,
                              MonocularInitializer::DepthRegularizer* reg)
      : init_(*init), frame_(frame), level_(level), state_(*state), reg_(*reg), np_(init->points_.size()) {}

  int NumParameters() const override { return 8 + static_cast<int>(np_); }
  double Linearize() override {
    State& s = state_;
    if (!linearized_) {  // the level's start; later states come with their system
      s.E = Evaluate(&s);
      linearized_ = true;
    }
    b_.resize(NumParameters());
    b_.head<8>() = -s.g;
    for (size_t i = 0; i < np_; ++i) b_(8 + static_cast<Eigen::Index>(i)) = -s.g_r[i];
    return s.E;
  }
  const Eigen::VectorXd& Rhs() const override { return b_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override {
    d->resize(NumParameters());
    d->head<8>() = state_.H.diagonal();
    for (size_t i = 0; i < np_; ++i) (*d)(8 + static_cast<Eigen::Index>(i)) = state_.H_rr[i];
  }
  // Schur complement of the (damped) inverse depths, then back-substitution.
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* dx, double* residual_dot,
                   IterationSummary* it) override {
    // D = diag(H) (Scaling::kDiagonal): H_ii + lambda H_ii as the product H_ii (1 + lambda).
    const double f = damping ? 1.0 + it->lambda : 1.0;
    const State& s = state_;
    Matrix8d S = s.H;
    Vector8d bs = rhs.head<8>();
    for (int d = 0; d < 8; ++d) S(d, d) *= f;
    hrr_.resize(np_);
    const bool symmetric = init_.options_.cached_evaluate;
#if DVIO_INITIALIZER_AVX2
    if (symmetric && init_.options_.avx2_accumulate && CpuHasAvx2() && np_ > 0) {
      static_assert(sizeof(Vector8d) == 8 * sizeof(double), "H_xr is contiguous");
      for (size_t i = 0; i < np_; ++i) hrr_[i] = s.H_rr[i] * f;
      SchurLowerAvx2(s.H_xr[0].data(), hrr_.data(), rhs.data() + 8, np_, S.data(), bs.data());
    } else
#endif
    for (size_t i = 0; i < np_; ++i) {
      const Eigen::Index k = 8 + static_cast<Eigen::Index>(i);
      hrr_[i] = s.H_rr[i] * f;
      if (symmetric) {
        // The lower triangle only (S is symmetric, and (a_r a_c) / h = (a_c a_r) / h):
        // 36 divisions instead of 64, the same values; the upper one is mirrored below.
        const Vector8d& a = s.H_xr[i];
        const double h = hrr_[i];
        for (int c = 0; c < 8; ++c) {
          for (int r = c; r < 8; ++r) S(r, c) -= (a[r] * a[c]) / h;
        }
      } else {
        S -= s.H_xr[i] * s.H_xr[i].transpose() / hrr_[i];
      }
      bs -= s.H_xr[i] * (rhs(k) / hrr_[i]);
    }
    if (symmetric) S.triangularView<Eigen::StrictlyUpper>() = S.transpose();
    const Vector8d x = S.ldlt().solve(bs);
    *residual_dot = 0;
    if (!x.allFinite()) return false;
    dx->resize(NumParameters());
    dx->head<8>() = x;
    for (size_t i = 0; i < np_; ++i) {
      const Eigen::Index k = 8 + static_cast<Eigen::Index>(i);
      (*dx)(k) = (rhs(k) - s.H_xr[i].dot(x)) / hrr_[i];
    }
    return true;
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    const MonocularInitializerOptions& o = init_.options_;
    State& c = candidate_[slot];
    c.idepths.resize(np_);
    for (size_t i = 0; i < np_; ++i) {
      c.idepths[i] = std::clamp(state_.idepths[i] + step(8 + static_cast<Eigen::Index>(i)), o.min_idepth, o.max_idepth);
    }
    c.T = ApplyLeftIncrement(state_.T, step.head<6>());
    c.ab = {state_.ab.a + step[6], state_.ab.b + step[7]};
    c.E = Evaluate(&c);
    return c.E;
  }
  void AcceptCandidate(int slot) override {
    std::swap(state_, candidate_[slot]);
    // DSO: the first accepted state without the alpha prior snaps; from then on every
    // accepted step updates the depths' targets iR (optReg). The state's energy, gradient and
    // curvature are moved from the old prior to the new one (the next Linearize reports it).
    const bool couple = init_.options_.coupling_weight > 0.0 && !state_.alpha_on;
    if (!couple || (!reg_.coupled && state_.alpha_on)) return;
    State& s = state_;
    for (size_t i = 0; i < np_; ++i) {
      double e = 0.0, g = 0.0, h = 0.0;
      init_.AddDepthPrior(reg_, i, s.alpha_on, s.idepths[i], &e, &g, &h);
      s.E -= e;
      s.prior -= e;
      s.g_r[i] -= g;
      s.H_rr[i] -= h;
    }
    reg_.coupled = true;
    init_.UpdateRegularizer(s.idepths, &reg_);
    for (size_t i = 0; i < np_; ++i) {
      double e = 0.0, g = 0.0, h = 0.0;
      init_.AddDepthPrior(reg_, i, s.alpha_on, s.idepths[i], &e, &g, &h);
      s.E += e;
      s.prior += e;
      s.g_r[i] += g;
      s.H_rr[i] += h;
    }
  }
  double StateNorm() const override { return 0.0; }
  double StepNorm(const Eigen::VectorXd& dx) const override { return Vector8d(dx.head<8>()).norm(); }

 private:
  double Evaluate(State* s) {
    return init_.Evaluate(frame_, level_, s->T, s->ab, s->idepths, &s->H, &s->g, &s->H_xr, &s->H_rr, &s->g_r, &s->n,
                          &s->n_out, &s->prior, &s->alpha_on, reg_);
  }
  MonocularInitializer& init_;
  const ImagePyramid& frame_;
  const int level_;
  State& state_;
  MonocularInitializer::DepthRegularizer& reg_;
  const size_t np_;
  bool linearized_ = false;
  State candidate_[2];
  Eigen::VectorXd b_;
  std::vector<double> hrr_;
};

double MonocularInitializer::Optimize(const ImagePyramid& frame, SE3* T, AffineBrightness* ab,
                                      std::vector<double>* idepths, bool* alpha_on, DepthRegularizer* reg) {
  const int levels = std::min(options_.num_levels, std::min(first_.num_levels(), frame.num_levels()));
  MonocularInitializerProblem::State state;
  state.T = *T;
  state.ab = *ab;
  state.idepths = std::move(*idepths);
  const TrustRegionMinimizer minimizer(InitializerTrustRegionOptions(options_));
  for (int level = levels - 1; level >= 0; --level) {
    MonocularInitializerProblem problem(this, frame, level, &state, reg);
    minimizer.Minimize(&problem);
  }
  *T = state.T;
  *ab = state.ab;
  *idepths = std::move(state.idepths);
  *alpha_on = state.alpha_on;
  return state.E;
}

bool MonocularInitializer::TryDirections(const ImagePyramid& frame, const DepthRegularizer& reg_start, SE3* T_io,
                                         AffineBrightness* ab_io, std::vector<double>* idepths_io,
                                         double* common_ratio, const SO3* R_seed) {
  // The snap decides the translation direction: the fit with free inverse depths has
  // mirrored local minima (reversed translation with inverted depth order, the
  // bas-relief ambiguity of small baselines), and the basin of the true direction from
  // unit inverse depths is narrow. Restart from 26 directions (the axes, the face and
  // the space diagonals of a cube: at most 27 deg from any direction) at the current
  // translation length and keep the lowest energy. Six axis directions were not enough:
  // on a floor-dominated MH_02-replay start (sideways-backward motion, 33 deg from the
  // nearest axis) every axis restart stayed 2-4x above the true solution's energy and the
  // kept solution was 100 deg off, which the map never recovered from.
  SE3& T = *T_io;
  AffineBrightness& ab = *ab_io;
  std::vector<double>& idepths = *idepths_io;
  int n = 0, n_out = 0;
  double prior = 0.0;
  bool replaced = false;
  const DepthRegularizer plain{false, std::vector<double>(points_.size(), 1.0)};
  // Level-0 energy of every point (data only; -1 when it projects out of view).
  auto point_energies = [&](const SE3& T_e, const AffineBrightness& ab_e, const std::vector<double>& id_e,
                            std::vector<double>* e) {
    bool on_e = false;
    const double E = Evaluate(frame, 0, T_e, ab_e, id_e, nullptr, nullptr, nullptr, nullptr, nullptr, &n, &n_out,
                              &prior, &on_e, plain);
    e->resize(points_.size());
    for (size_t i = 0; i < points_.size(); ++i) (*e)[i] = points_[i].residuals > 0 ? points_[i].energy : -1.0;
    return E;
  };
  // Sums of two solutions' point energies over the points in view in both.
  auto common_sums = [&](const std::vector<double>& a, const std::vector<double>& b, double* s_a, double* s_b) {
    *s_a = *s_b = 0.0;
    for (size_t i = 0; i < points_.size(); ++i) {
      if (a[i] < 0.0 || b[i] < 0.0) continue;
      *s_a += a[i];
      *s_b += b[i];
    }
  };
  std::vector<double> e_best, e_h;
  double best = point_energies(T, ab, idepths, &e_best);
  const std::vector<double> e_start = e_best;
  const double len = std::max(T.translation().norm(), 2.0 * std::sqrt(options_.alpha_cap / std::max(options_.alpha_weight, 1e-12)));
  const int seeds = R_seed ? 2 : 1;
  for (int d = 0; d < 27 * seeds; ++d) {
    const Eigen::Vector3d grid(d % 3 - 1, (d / 3) % 3 - 1, (d / 9) % 3 - 1);
    if (grid.isZero()) continue;
    // From the best solution so far's rotation (as before the seed), then from the seed's.
    SE3 T_h(d < 27 ? T.rotation() : *R_seed, len * grid.normalized());
    AffineBrightness ab_h = ab;
    std::vector<double> idepths_h(points_.size(), 1.0);
    bool on_h = false;
    DepthRegularizer reg_h = reg_start;
    Optimize(frame, &T_h, &ab_h, &idepths_h, &on_h, &reg_h);
    if (on_h) continue;
    // Compared on one energy: the data and the pull towards 1 (each hypothesis has its own
    // iR, which must not decide between them). With compare_common_points, only over the
    // points in view in both solutions (data only): the constant out-of-view penalty is
    // several times what a mismatched in-view point costs on low-contrast images, so the
    // whole-frame energy prefers any solution that keeps more points in the image.
    const double E_h = point_energies(T_h, ab_h, idepths_h, &e_h);
    bool better = E_h < best;
    if (options_.compare_common_points) {
      double s_h = 0.0, s_best = 0.0;
      common_sums(e_h, e_best, &s_h, &s_best);
      better = s_h < s_best;
    }
    if (better) {
      best = E_h;
      e_best.swap(e_h);
      T = T_h;
      ab = ab_h;
      idepths.swap(idepths_h);
      reg_ = std::move(reg_h);
      replaced = true;
    }
  }
  if (replaced && common_ratio) {
    // The winner against the solution it replaces, on the points in view in both.
    double s_w = 0.0, s_0 = 0.0;
    common_sums(e_best, e_start, &s_w, &s_0);
    *common_ratio = s_0 > 0.0 ? s_w / s_0 : 0.0;
  }
  return replaced;
}

void MonocularInitializer::FitView(const ImagePyramid& frame, const std::vector<double>& idepths, SE3* T_io,
                                   AffineBrightness* ab_io, std::vector<double>* e, bool rotation_only) {
  // The alpha prior (a pull of the translation to zero) must not act on a refit: off here.
  const double alpha_weight = options_.alpha_weight;
  options_.alpha_weight = 0.0;
  const DepthRegularizer plain{false, std::vector<double>(points_.size(), 1.0)};
  const int levels = std::min(options_.num_levels, std::min(first_.num_levels(), frame.num_levels()));
  Eigen::Matrix<double, 8, 8> H;
  Eigen::Matrix<double, 8, 1> g;
  std::vector<Eigen::Matrix<double, 8, 1>> H_xr;
  std::vector<double> H_rr, g_r;
  int n = 0, n_out = 0;
  double prior = 0.0;
  bool on = false;
  SE3 T = *T_io;
  AffineBrightness ab = *ab_io;
  for (int level = levels - 1; level >= 0; --level) {
    double lambda = options_.lambda_initial;
    double E = Evaluate(frame, level, T, ab, idepths, &H, &g, &H_xr, &H_rr, &g_r, &n, &n_out, &prior, &on, plain);
    for (int it = 0; it < options_.iterations_per_level; ++it) {
      Eigen::Matrix<double, 8, 8> A = H;
      for (int d = 0; d < 8; ++d) A(d, d) *= 1.0 + lambda;
      if (rotation_only) {
        for (int d = 3; d < 6; ++d) {
          A.row(d).setZero();
          A.col(d).setZero();
          A(d, d) = 1.0;
        }
      }
      Eigen::Matrix<double, 8, 1> rhs = -g;
      if (rotation_only) rhs.segment<3>(3).setZero();
      const Eigen::Matrix<double, 8, 1> dx = A.ldlt().solve(rhs);
      if (!dx.allFinite()) break;
      const SE3 T_c = ApplyLeftIncrement(T, dx.head<6>());
      const AffineBrightness ab_c{ab.a + dx[6], ab.b + dx[7]};
      Eigen::Matrix<double, 8, 8> H_c;
      Eigen::Matrix<double, 8, 1> g_c;
      const double E_c =
          Evaluate(frame, level, T_c, ab_c, idepths, &H_c, &g_c, &H_xr, &H_rr, &g_r, &n, &n_out, &prior, &on, plain);
      if (E_c < E) {
        T = T_c;
        ab = ab_c;
        E = E_c;
        H = H_c;
        g = g_c;
        lambda = std::max(lambda / options_.lambda_decrease, options_.lambda_min);
      } else {
        lambda *= options_.lambda_increase;
        if (lambda > options_.lambda_max) break;
      }
      if (dx.norm() < options_.convergence_step) break;
    }
  }
  Evaluate(frame, 0, T, ab, idepths, nullptr, nullptr, nullptr, nullptr, nullptr, &n, &n_out, &prior, &on, plain);
  options_.alpha_weight = alpha_weight;
  e->resize(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) (*e)[i] = points_[i].residuals > 0 ? points_[i].energy : -1.0;
  *T_io = T;
  *ab_io = ab;
}

bool MonocularInitializer::CompareOnEarlierViews(const SE3& T, const std::vector<double>& idepths, const SE3& T_r,
                                                 const std::vector<double>& idepths_r, double* s_kept,
                                                 double* s_repl, int* views) {
  *s_kept = *s_repl = 0.0;
  *views = 0;
  const size_t current = poses_.size() - 1;
  const double len = T.translation().norm();
  const int want = options_.recheck_views;
  std::vector<size_t> picked;
  for (int j = 1; j <= want; ++j) {
    // The kept view whose path share is nearest j / (want + 1) of the current one's.
    const double target = len * j / (want + 1);
    size_t best = views_.size();
    double best_d = 1e300;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (views_[v].pose >= current) continue;
      if (std::find(picked.begin(), picked.end(), v) != picked.end()) continue;
      const double d = std::abs(poses_[views_[v].pose].translation().norm() - target);
      if (d < best_d) {
        best_d = d;
        best = v;
      }
    }
    if (best == views_.size()) break;
    picked.push_back(best);
  }
  std::vector<double> e_k, e_r;
  for (size_t v : picked) {
    const View& view = views_[v];
    const SE3& P = poses_[view.pose];
    SE3 T_k = P;
    AffineBrightness ab_k = brightnesses_[view.pose], ab_r = ab_k;
    // The replacement's start: the view's rotation and its share of the path, along T_r.
    const double f = len > 0.0 ? P.translation().norm() / len : 0.0;
    SE3 T_rv(P.rotation(), f * T_r.translation());
    FitView(view.pyramid, idepths, &T_k, &ab_k, &e_k);
    FitView(view.pyramid, idepths_r, &T_rv, &ab_r, &e_r);
    for (size_t i = 0; i < points_.size(); ++i) {
      if (e_k[i] < 0.0 || e_r[i] < 0.0) continue;
      *s_kept += e_k[i];
      *s_repl += e_r[i];
    }
    ++*views;
  }
  return *views > 0;
}

MonocularInitializer::State MonocularInitializer::AddFrame(const ImagePyramid& frame) {
  if (state_ == State::kNoFirstFrame) return state_;
  if (state_ == State::kSuccess || state_ == State::kFailed) return state_;
  // Constant-velocity start from the last two poses (frame 0's is the identity): on a fast
  // rotating start (2.7 deg per frame, V1_02-replay from 40 s) frame 2 started at frame 1's
  // pose converged to a translation that mimics the rotation and every later frame followed
  // it (InitializerReplayTest).
  SE3 T = T_cur_first_;
  if (poses_.size() >= 2) {
    T = ConstantVelocityStart(poses_.back(), poses_[poses_.size() - 2]);
  } else if (poses_.size() == 1 && options_.constant_velocity_from_first) {
    T = ConstantVelocityStart(poses_.back(), SE3());
  }
  AffineBrightness ab = brightness_;
  if (snapped_at_ < 0) {
    // Not snapped yet: rotation only so far; every frame starts from zero translation and
    // unit inverse depths (DSO).
    T = SE3(T.rotation(), Eigen::Vector3d::Zero());
    for (Point& p : points_) p.idepth = 1.0;
    reg_ = {false, std::vector<double>(points_.size(), 1.0)};
  }
  std::vector<double> idepths(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) idepths[i] = points_[i].idepth;
  const SE3 T_start = T;
  const AffineBrightness ab_start = ab;
  bool alpha_on = true;
  const DepthRegularizer reg_start = reg_;
  Optimize(frame, &T, &ab, &idepths, &alpha_on, &reg_);
  if (!alpha_on && snapped_at_ < 0 && options_.snap_hypotheses) {
    SO3 R_seed;
    // Only a snap at frame 1: later snaps follow rotation-only fits of the frames before.
    const bool seed = options_.snap_rotation_seed && poses_.empty();
    if (seed) {
      SE3 T_rot(T_start.rotation(), Eigen::Vector3d::Zero());
      AffineBrightness ab_rot = ab_start;
      std::vector<double> e_rot;
      FitView(frame, std::vector<double>(points_.size(), 1.0), &T_rot, &ab_rot, &e_rot, true);
      R_seed = T_rot.rotation();
    }
    TryDirections(frame, reg_start, &T, &ab, &idepths, nullptr, seed ? &R_seed : nullptr);
  }
  int n = 0, n_out = 0;
  double prior = 0.0;
  for (size_t i = 0; i < points_.size(); ++i) points_[i].idepth = idepths[i];
  T_cur_first_ = T;
  brightness_ = ab;
  poses_.push_back(T);
  brightnesses_.push_back(ab);
  // Quality of the final solution: RMSE over the inlier residuals (out-of-view points and
  // outliers, e.g. occlusions, are counted by the inlier fraction instead).
  Evaluate(frame, 0, T, ab, idepths, nullptr, nullptr, nullptr, nullptr, nullptr, &n, &n_out, &prior, &alpha_on, reg_);
  last_rmse_ = eval_.inliers > 0 ? std::sqrt(eval_.inlier_energy / eval_.inliers) : 1e9;
  last_in_view_ = n > 0 ? static_cast<double>(eval_.in_view) / n : 0.0;
  if (!alpha_on && snapped_at_ < 0) snapped_at_ = static_cast<int>(poses_.size());
  if (snapped_at_ >= 0 && options_.recheck_views > 0 && options_.recheck_directions && options_.snap_hypotheses) {
    // Kept for the re-check's earlier views: every view_stride_-th frame after the snap; when
    // the buffer is full every other one goes and the stride doubles (the views stay spread).
    if (++views_skipped_ >= view_stride_) {
      views_skipped_ = 0;
      views_.push_back({poses_.size() - 1, frame});
      if (static_cast<int>(views_.size()) > options_.recheck_view_buffer) {
        std::vector<View> kept;
        for (size_t v = 0; v < views_.size(); v += 2) kept.push_back(std::move(views_[v]));
        views_.swap(kept);
        view_stride_ *= 2;
      }
    }
  }
  std::vector<double> sorted = idepths;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  last_parallax_ = T.translation().norm() * median;
  // A diverged solution: translation beyond max_parallax median depths. Seen on fast-rotating
  // field-scene starts (V2_02-replay from 32 s) as a backward translation of hundreds of
  // median depths that squeezes every point into a few pixels of uniform texture (all in
  // view, inlier RMSE 0.2): give up and restart on a new frame 0.
  if (options_.max_parallax > 0.0 && last_parallax_ > options_.max_parallax) {
    state_ = State::kFailed;
    views_ = {};  // the re-check's frames are not needed any more
    message_ = "diverged: parallax " + std::to_string(last_parallax_) + " above " +
               std::to_string(options_.max_parallax) + " after " + std::to_string(poses_.size()) + " frames";
    return state_;
  }
  // Inlier fraction among the residuals of points still in view.
  const double inliers = eval_.in_view > 0 ? static_cast<double>(eval_.inliers) / eval_.in_view : 0.0;
  const bool settled = snapped_at_ >= 0 && static_cast<int>(poses_.size()) - snapped_at_ >= options_.frames_after_snap;
  const bool ready = static_cast<int>(poses_.size()) >= options_.min_frames && settled &&
                     last_parallax_ > options_.min_parallax && last_rmse_ < options_.max_rmse &&
                     inliers > options_.min_inlier_fraction;
  if (ready && options_.recheck_directions && options_.snap_hypotheses) {
    // The direction chosen at the snap (small parallax) again against the 26 restarts, now
    // at the parallax that would end the initialization: a better one more than
    // recheck_min_angle_deg away replaces the solution and the settling starts over.
    SE3 T_r = T;
    AffineBrightness ab_r = ab;
    std::vector<double> idepths_r = idepths;
    DepthRegularizer reg_keep = reg_;
    const DepthRegularizer reg_fresh{false, std::vector<double>(points_.size(), 1.0)};
    double ratio = 1.0;
    if (TryDirections(frame, reg_fresh, &T_r, &ab_r, &idepths_r, &ratio)) {
      const double cosang = T_r.translation().normalized().dot(T.translation().normalized());
      const double angle_deg = std::acos(std::clamp(cosang, -1.0, 1.0)) * 180.0 / M_PI;
      double s_kept = 0.0, s_repl = 0.0;
      int views = 0;
      const bool rejected = angle_deg > options_.recheck_min_angle_deg && options_.recheck_views > 0 &&
                            CompareOnEarlierViews(T, idepths, T_r, idepths_r, &s_kept, &s_repl, &views) &&
                            s_repl >= s_kept;
      if (rejected) {
        recheck_note_ = "; a re-checked direction " + std::to_string(angle_deg) + " deg away (ratio " +
                        std::to_string(ratio) + ") fit " + std::to_string(views) +
                        " earlier views worse (ratio " + std::to_string(s_kept > 0.0 ? s_repl / s_kept : 0.0) +
                        "), kept";
      }
      if (angle_deg > options_.recheck_min_angle_deg && !rejected) {
        const std::string views_note =
            views > 0 ? ", earlier views' ratio " + std::to_string(s_kept > 0.0 ? s_repl / s_kept : 0.0) : "";
        for (size_t i = 0; i < points_.size(); ++i) points_[i].idepth = idepths_r[i];
        // The earlier frames' translations followed the old direction: they keep their
        // rotation and their share of the path length, along the new translation.
        const double last = T.translation().norm();
        for (SE3& P : poses_) {
          const double f = last > 0.0 ? P.translation().norm() / last : 0.0;
          P = SE3(P.rotation(), f * T_r.translation());
        }
        T_cur_first_ = poses_.back() = T_r;
        brightness_ = brightnesses_.back() = ab_r;
        snapped_at_ = static_cast<int>(poses_.size());
        message_ = "waiting for parallax (direction re-checked: moved " + std::to_string(angle_deg) +
                   " deg, common-point energy ratio " + std::to_string(ratio) + views_note + ")";
        return state_;
      }
    }
    reg_ = std::move(reg_keep);  // the kept solution's regularizer
    // The restarts' evaluations overwrote the per-point statistics (points() selects by them).
    Evaluate(frame, 0, T, ab, idepths, nullptr, nullptr, nullptr, nullptr, nullptr, &n, &n_out, &prior, &alpha_on, reg_);
  }
  if (ready) {
    // The first keyframe's inverse depths: iR once coupled (DSO), then normalized: median
    // inverse depth 1 -> idepth / m, translation * m.
    if (reg_.coupled) {
      for (size_t i = 0; i < points_.size(); ++i) points_[i].idepth = reg_.target[i];
    }
    for (Point& p : points_) p.idepth /= median;
    for (SE3& P : poses_) P = SE3(P.rotation(), P.translation() * median);
    T_cur_first_ = poses_.back();
    state_ = State::kSuccess;
    views_ = {};  // the re-check's frames are not needed any more
    message_ = "initialized after " + std::to_string(poses_.size()) + " frames, parallax " +
               std::to_string(last_parallax_) + ", rmse " + std::to_string(last_rmse_) + recheck_note_;
    return state_;
  }
  if (static_cast<int>(poses_.size()) >= options_.max_frames) {
    state_ = State::kFailed;
    views_ = {};  // the re-check's frames are not needed any more
    message_ = "no sufficient parallax after " + std::to_string(poses_.size()) + " frames (parallax " +
               std::to_string(last_parallax_) + ", need " + std::to_string(options_.min_parallax) +
               "; rmse " + std::to_string(last_rmse_) + ")";
  } else {
    message_ = "waiting for parallax (" + std::to_string(last_parallax_) + " of " +
               std::to_string(options_.min_parallax) + (snapped() ? ", snapped" : ", rotation only so far") + ")";
  }
  return state_;
}

std::vector<Eigen::Vector2d> MonocularInitializer::candidate_pixels() const {
  std::vector<Eigen::Vector2d> out;
  for (const Point& p : points_) out.push_back(p.pixel);
  return out;
}

std::vector<double> MonocularInitializer::candidate_idepths() const {
  std::vector<double> out;
  for (const Point& p : points_) out.push_back(p.idepth);
  return out;
}

double MonocularInitializer::LinearizeAt(const ImagePyramid& frame, int level, const SE3& T, const AffineBrightness& ab,
                                         const std::vector<double>& idepths, Eigen::Matrix<double, 8, 8>* H,
                                         Eigen::Matrix<double, 8, 1>* g, std::vector<Eigen::Matrix<double, 8, 1>>* H_xr,
                                         std::vector<double>* H_rr, std::vector<double>* g_r) const {
  if (idepths.size() != points_.size()) {
    throw std::invalid_argument("MonocularInitializer::LinearizeAt: " + std::to_string(idepths.size()) +
                                " inverse depths for " + std::to_string(points_.size()) + " points");
  }
  MonocularInitializer copy = *this;  // Evaluate updates per-point statistics
  int n = 0, n_out = 0;
  double prior = 0.0;
  bool alpha_on = false;
  return copy.Evaluate(frame, level, T, ab, idepths, H, g, H_xr, H_rr, g_r, &n, &n_out, &prior, &alpha_on, reg_);
}

std::vector<ReferencePoint> MonocularInitializer::points() const {
  std::vector<ReferencePoint> out;
  for (const Point& p : points_) {
    // Well constrained (data curvature dominates the prior) and photometrically consistent.
    if (p.residuals == 0 || p.hessian < 10.0 * options_.idepth_prior_weight) continue;
    if (p.energy / p.residuals > options_.huber_threshold * options_.huber_threshold) continue;
    out.push_back({p.pixel, p.idepth, 1.0});
  }
  return out;
}

}  // namespace dvio
