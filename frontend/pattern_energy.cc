// The pattern's Huber energy kernel (see pattern_energy.h).
#include "dvio/frontend/pattern_energy.h"

#include "dvio/frontend/cpu_features.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define DVIO_PATTERN_AVX2 1
#include <immintrin.h>
#else
#define DVIO_PATTERN_AVX2 0
#endif

namespace dvio {

double PatternHuberEnergyPortable(const PatternEnergyArgs& a, double ux, double uy) {
  float x[kPatternSize], y[kPatternSize];
  int outside = 0;
  const float x_hi = static_cast<float>(a.width - 1), y_hi = static_cast<float>(a.height - 1);
  for (int k = 0; k < kPatternSize; ++k) {
    x[k] = static_cast<float>(ux + a.ox[k]);
    y[k] = static_cast<float>(uy + a.oy[k]);
    outside |= !(x[k] >= 0.f && y[k] >= 0.f && x[k] < x_hi && y[k] < y_hi);
  }
  if (a.check_inside && outside) return kPatternOutsideEnergy;
  double e[kPatternSize];
  for (int k = 0; k < kPatternSize; ++k) {
    const int ix = static_cast<int>(x[k]), iy = static_cast<int>(y[k]);
    const float dx = x[k] - ix, dy = y[k] - iy;
    const float* p = a.image + 3 * (static_cast<ptrdiff_t>(iy) * a.width + ix);
    const float* q = p + 3 * a.width;
    const float I = (1 - dx) * (1 - dy) * p[0] + dx * (1 - dy) * p[3] + (1 - dx) * dy * q[0] + dx * dy * q[3];
    const double r = I - a.ref[k];
    const double ar = std::abs(r);
    const double m = std::min(ar, a.huber);
    e[k] = m * (2.0 * ar - m);
  }
  double sum = 0.0;
  for (int k = 0; k < kPatternSize; ++k) sum += e[k];
  return sum;
}

bool PatternSamplesPortable(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]) {
  const float x_hi = static_cast<float>(a.width - 1), y_hi = static_cast<float>(a.height - 1);
  for (int k = 0; k < kPatternSize; ++k) {
    const float x = static_cast<float>(ux + a.ox[k]), y = static_cast<float>(uy + a.oy[k]);
    if (a.check_inside && !(x >= 0.f && y >= 0.f && x < x_hi && y < y_hi)) return false;
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const float w00 = (1 - dx) * (1 - dy), w10 = dx * (1 - dy), w01 = (1 - dx) * dy, w11 = dx * dy;
    const float* p = a.image + 3 * (static_cast<ptrdiff_t>(iy) * a.width + ix);
    const float* q = p + 3 * a.width;
    for (int c = 0; c < 3; ++c) out[k][c] = w00 * p[c] + w10 * p[3 + c] + w01 * q[c] + w11 * q[3 + c];
    out[k][3] = 0.f;
  }
  return true;
}

#if DVIO_PATTERN_AVX2
namespace {

// The four bilinear corners' intensities of the 8 pattern pixels, lane k = pixel k: p0 at
// image[i00_k], p3 at image[i00_k + 3] (the right neighbour), q0 / q3 the same one row down
// (row = 3 width floats). The values of four 8-lane gathers, but from 16 unaligned 4-float
// loads ([I, gx, gy, I_right] of a pixel and the row below) and two 4 x 4 half-transposes:
// the gathers were ~70 % of the trace kernel's samples (AMD Zen). Reads no float the
// gathers do not (image[i00 + 3] is the right neighbour's I).
__attribute__((target("avx2"))) inline void CornerIntensities(const float* image, __m256i i00, int row, __m256* p0,
                                                              __m256* p3, __m256* q0, __m256* q3) {
  alignas(32) int idx[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(idx), i00);
  for (int rw = 0; rw < 2; ++rw) {
    const float* base = image + (rw == 0 ? 0 : row);
    // r_j = [pixel j's 4 floats | pixel j + 4's 4 floats], j = 0..3.
    const __m256 r0 = _mm256_loadu2_m128(base + idx[4], base + idx[0]);
    const __m256 r1 = _mm256_loadu2_m128(base + idx[5], base + idx[1]);
    const __m256 r2 = _mm256_loadu2_m128(base + idx[6], base + idx[2]);
    const __m256 r3 = _mm256_loadu2_m128(base + idx[7], base + idx[3]);
    const __m256 lo01 = _mm256_unpacklo_ps(r0, r1), lo23 = _mm256_unpacklo_ps(r2, r3);  // elements 0, 1
    const __m256 hi01 = _mm256_unpackhi_ps(r0, r1), hi23 = _mm256_unpackhi_ps(r2, r3);  // elements 2, 3
    const __m256 c0 = _mm256_shuffle_ps(lo01, lo23, _MM_SHUFFLE(1, 0, 1, 0));  // element 0 of pixels 0..7
    const __m256 c3 = _mm256_shuffle_ps(hi01, hi23, _MM_SHUFFLE(3, 2, 3, 2));  // element 3 of pixels 0..7
    if (rw == 0) {
      *p0 = c0;
      *p3 = c3;
    } else {
      *q0 = c0;
      *q3 = c3;
    }
  }
}

// The 8 pattern pixels' coordinates (double centre + offset, rounded to float), integer
// corners and bilinear fractions as lanes, each the portable loop's operation; false when
// check_inside is set and a pixel is outside [0, w - 1) x [0, h - 1).
struct PatternLanes {
  __m256i ix, iy;
  __m256 dx, dy, mdx, mdy;
};
__attribute__((target("avx2"))) inline bool PatternLanesAvx2(const PatternEnergyArgs& a, double ux, double uy,
                                                              PatternLanes* l) {
  const __m256d x_lo = _mm256_add_pd(_mm256_set1_pd(ux), _mm256_loadu_pd(a.ox));
  const __m256d x_hi4 = _mm256_add_pd(_mm256_set1_pd(ux), _mm256_loadu_pd(a.ox + 4));
  const __m256d y_lo = _mm256_add_pd(_mm256_set1_pd(uy), _mm256_loadu_pd(a.oy));
  const __m256d y_hi4 = _mm256_add_pd(_mm256_set1_pd(uy), _mm256_loadu_pd(a.oy + 4));
  const __m256 x = _mm256_set_m128(_mm256_cvtpd_ps(x_hi4), _mm256_cvtpd_ps(x_lo));
  const __m256 y = _mm256_set_m128(_mm256_cvtpd_ps(y_hi4), _mm256_cvtpd_ps(y_lo));
  if (a.check_inside) {
    const __m256 zero = _mm256_setzero_ps();
    const __m256 in = _mm256_and_ps(
        _mm256_and_ps(_mm256_cmp_ps(x, zero, _CMP_GE_OQ), _mm256_cmp_ps(y, zero, _CMP_GE_OQ)),
        _mm256_and_ps(_mm256_cmp_ps(x, _mm256_set1_ps(static_cast<float>(a.width - 1)), _CMP_LT_OQ),
                      _mm256_cmp_ps(y, _mm256_set1_ps(static_cast<float>(a.height - 1)), _CMP_LT_OQ)));
    if (_mm256_movemask_ps(in) != 0xFF) return false;
  }
  l->ix = _mm256_cvttps_epi32(x);
  l->iy = _mm256_cvttps_epi32(y);
  l->dx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(l->ix));
  l->dy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(l->iy));
  const __m256 one = _mm256_set1_ps(1.0f);
  l->mdx = _mm256_sub_ps(one, l->dx);
  l->mdy = _mm256_sub_ps(one, l->dy);
  return true;
}

// Lane k of every register is pattern pixel k; each step is the portable loop's operation
// (same rounding: no FMA is enabled, conversions round to nearest, truncation as the cast).
__attribute__((target("avx2"))) double EnergyAvx2(const PatternEnergyArgs& a, double ux, double uy) {
  PatternLanes l;
  if (!PatternLanesAvx2(a, ux, uy, &l)) return kPatternOutsideEnergy;
  const __m256i ix = l.ix, iy = l.iy;
  const __m256 dx = l.dx, dy = l.dy, mdx = l.mdx, mdy = l.mdy;
  // Float index of the top-left corner's intensity: 3 (iy w + ix) (< 2^31, checked).
  const __m256i w = _mm256_set1_epi32(a.width);
  const __m256i pix = _mm256_add_epi32(_mm256_mullo_epi32(iy, w), ix);
  const __m256i i00 = _mm256_add_epi32(pix, _mm256_add_epi32(pix, pix));
  __m256 p0, p3, q0, q3;
  CornerIntensities(a.image, i00, 3 * a.width, &p0, &p3, &q0, &q3);
  // (1 - dx) (1 - dy) p0 + dx (1 - dy) p3 + (1 - dx) dy q0 + dx dy q3, left to right.
  __m256 I = _mm256_mul_ps(_mm256_mul_ps(mdx, mdy), p0);
  I = _mm256_add_ps(I, _mm256_mul_ps(_mm256_mul_ps(dx, mdy), p3));
  I = _mm256_add_ps(I, _mm256_mul_ps(_mm256_mul_ps(mdx, dy), q0));
  I = _mm256_add_ps(I, _mm256_mul_ps(_mm256_mul_ps(dx, dy), q3));
  const __m256d huber = _mm256_set1_pd(a.huber), two = _mm256_set1_pd(2.0);
  const __m256d sign = _mm256_set1_pd(-0.0);
  double e[kPatternSize];
  for (int h = 0; h < 2; ++h) {
    const __m256d Id = _mm256_cvtps_pd(h == 0 ? _mm256_castps256_ps128(I) : _mm256_extractf128_ps(I, 1));
    const __m256d r = _mm256_sub_pd(Id, _mm256_loadu_pd(a.ref + 4 * h));
    const __m256d ar = _mm256_andnot_pd(sign, r);
    const __m256d m = _mm256_min_pd(huber, ar);  // (huber < ar) ? huber : ar = std::min(ar, huber)
    _mm256_storeu_pd(e + 4 * h, _mm256_mul_pd(m, _mm256_sub_pd(_mm256_mul_pd(two, ar), m)));
  }
  double sum = 0.0;
  for (int k = 0; k < kPatternSize; ++k) sum += e[k];
  return sum;
}

__attribute__((target("avx2"))) void EnergiesOnLineAvx2(const PatternEnergyArgs& a, double u0x, double u0y,
                                                         double dir_x, double dir_y, double step, double max_t, int n,
                                                         double* out) {
  for (int i = 0; i < n; ++i) {
    const double t = std::min(i * step, max_t);
    out[i] = EnergyAvx2(a, u0x + t * dir_x, u0y + t * dir_y);
  }
}

// PatternSamplesPortable with the coordinates, the inside test and the weights as 8 lanes
// (EnergyAvx2's operations), then per pixel (I, dI/dx, dI/dy) as one 4-float packet: the
// left corners from [I gx gy I'] at p, the right ones from [gy I' gx' gy'] at p + 2 rotated
// to [I' gx' gy' gy] (no read past the right neighbour), w00 P + w10 P' + w01 Q + w11 Q'.
__attribute__((target("avx2"))) bool SamplesAvx2(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]) {
  PatternLanes l;
  if (!PatternLanesAvx2(a, ux, uy, &l)) return false;
  const __m256i ix = l.ix, iy = l.iy;
  const __m256 dx = l.dx, dy = l.dy, mdx = l.mdx, mdy = l.mdy;
  alignas(32) float w00[kPatternSize], w10[kPatternSize], w01[kPatternSize], w11[kPatternSize];
  _mm256_store_ps(w00, _mm256_mul_ps(mdx, mdy));
  _mm256_store_ps(w10, _mm256_mul_ps(dx, mdy));
  _mm256_store_ps(w01, _mm256_mul_ps(mdx, dy));
  _mm256_store_ps(w11, _mm256_mul_ps(dx, dy));
  const __m256i pix = _mm256_add_epi32(_mm256_mullo_epi32(iy, _mm256_set1_epi32(a.width)), ix);
  alignas(32) int idx[kPatternSize];
  _mm256_store_si256(reinterpret_cast<__m256i*>(idx), _mm256_add_epi32(pix, _mm256_add_epi32(pix, pix)));
  const int row = 3 * a.width;
  for (int k = 0; k < kPatternSize; ++k) {
    const float* p = a.image + idx[k];
    const __m128 P = _mm_loadu_ps(p), Q = _mm_loadu_ps(p + row);
    const __m128 P1 = _mm_shuffle_ps(_mm_loadu_ps(p + 2), _mm_loadu_ps(p + 2), _MM_SHUFFLE(0, 3, 2, 1));
    const __m128 Q1 = _mm_shuffle_ps(_mm_loadu_ps(p + row + 2), _mm_loadu_ps(p + row + 2), _MM_SHUFFLE(0, 3, 2, 1));
    __m128 v = _mm_mul_ps(_mm_broadcast_ss(w00 + k), P);
    v = _mm_add_ps(v, _mm_mul_ps(_mm_broadcast_ss(w10 + k), P1));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_broadcast_ss(w01 + k), Q));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_broadcast_ss(w11 + k), Q1));
    _mm_storeu_ps(out[k], v);
  }
  return true;
}

bool Avx2Usable(const PatternEnergyArgs& a) {
  return static_cast<long long>(a.width) * a.height * 3 < (1LL << 31) - 8LL * a.width;
}

}  // namespace

bool PatternEnergyAvx2Available() { return CpuHasAvx2(); }

double PatternHuberEnergyAvx2(const PatternEnergyArgs& a, double ux, double uy) {
  return CpuHasAvx2() && Avx2Usable(a) ? EnergyAvx2(a, ux, uy) : PatternHuberEnergyPortable(a, ux, uy);
}

double PatternHuberEnergy(const PatternEnergyArgs& a, double ux, double uy) {
  return CpuHasAvx2() && Avx2Usable(a) ? EnergyAvx2(a, ux, uy) : PatternHuberEnergyPortable(a, ux, uy);
}

bool PatternSamples(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]) {
  return CpuHasAvx2() && Avx2Usable(a) ? SamplesAvx2(a, ux, uy, out) : PatternSamplesPortable(a, ux, uy, out);
}

void PatternHuberEnergiesOnLine(const PatternEnergyArgs& a, double u0x, double u0y, double dir_x, double dir_y,
                                double step, double max_t, int n, double* out) {
  if (CpuHasAvx2() && Avx2Usable(a)) {
    EnergiesOnLineAvx2(a, u0x, u0y, dir_x, dir_y, step, max_t, n, out);
    return;
  }
  for (int i = 0; i < n; ++i) {
    const double t = std::min(i * step, max_t);
    out[i] = PatternHuberEnergyPortable(a, u0x + t * dir_x, u0y + t * dir_y);
  }
}

#else

bool PatternEnergyAvx2Available() { return false; }
bool PatternSamples(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]) {
  return PatternSamplesPortable(a, ux, uy, out);
}
double PatternHuberEnergyAvx2(const PatternEnergyArgs& a, double ux, double uy) {
  return PatternHuberEnergyPortable(a, ux, uy);
}
double PatternHuberEnergy(const PatternEnergyArgs& a, double ux, double uy) {
  return PatternHuberEnergyPortable(a, ux, uy);
}
void PatternHuberEnergiesOnLine(const PatternEnergyArgs& a, double u0x, double u0y, double dir_x, double dir_y,
                                double step, double max_t, int n, double* out) {
  for (int i = 0; i < n; ++i) {
    const double t = std::min(i * step, max_t);
    out[i] = PatternHuberEnergyPortable(a, u0x + t * dir_x, u0y + t * dir_y);
  }
}

#endif

}  // namespace dvio
