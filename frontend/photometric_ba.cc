// Windowed photometric bundle adjustment (DSO TPAMI 2018 sec. II-C / IV-A; see
// photometric_ba.h).
#include "dvio/frontend/photometric_ba.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>

#include "dvio/frontend/cpu_features.h"
#include "dvio/frontend/pattern_energy.h"
#include "dvio/solvers/schur_complement.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace dvio {
namespace {

constexpr int kKf = 8;  // unknowns per keyframe: [dtheta (3), dp (3), a, b]

// Host intensities of a point's pattern.
std::array<float, kPatternSize> HostPattern(const PyramidLevel& image, const Eigen::Vector2d& pixel) {
  std::array<float, kPatternSize> out;
  for (int k = 0; k < kPatternSize; ++k) {
    out[k] = image.InterpolateIntensity(static_cast<float>(pixel.x() + kResidualPattern[k][0]),
                                        static_cast<float>(pixel.y() + kResidualPattern[k][1]));
  }
  return out;
}

// Sum over the pattern of the host's squared image gradient (ba.min_target_gradient_ratio).
double PatternGradientEnergy(const PyramidLevel& image, const Eigen::Vector2d& pixel) {
  double sum = 0.0;
  for (int k = 0; k < kPatternSize; ++k) {
    const Eigen::Vector3f v = image.Interpolate(static_cast<float>(pixel.x() + kResidualPattern[k][0]),
                                                static_cast<float>(pixel.y() + kResidualPattern[k][1]));
    sum += static_cast<double>(v[1]) * v[1] + static_cast<double>(v[2]) * v[2];
  }
  return sum;
}

double HuberEnergy(double r, double k) {
  const double a = std::abs(r);
  return a <= k ? r * r : k * (2.0 * a - k);
}

// The host pattern's intensity variance (population, over the kPatternSize samples; one pass,
// E[v^2] - E[v]^2 clamped at 0: intensities are 0-255, so the cancellation costs nothing here).
double PatternVariance(const std::array<float, kPatternSize>& pattern) {
  double mean = 0.0, mean_sq = 0.0;
  for (const float v : pattern) {
    mean += v;
    mean_sq += static_cast<double>(v) * v;
  }
  mean /= kPatternSize;
  return std::max(0.0, mean_sq / kPatternSize - mean * mean);
}

// A pair's outlier bound on its pattern energy (PhotometricBAOptions::contrast_outlier_ratio):
// the fixed outlier_energy, or below it the bound scaled by the host pattern's contrast as
// the target sees it (ea = exp(a_t - a_h)).
double PairOutlierEnergy(const PhotometricBAOptions& o, double ea, double host_variance) {
  if (!(o.contrast_outlier_ratio > 0.0)) return o.outlier_energy;
  const double scaled = o.contrast_outlier_ratio * kPatternSize * ea * ea * host_variance;
  return std::min(o.outlier_energy, std::max(o.contrast_outlier_floor, scaled));
}

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define DVIO_BA_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define DVIO_BA_CLONES
#endif

// The pattern's integer offsets as the kernel's double offsets.
constexpr std::array<double, kPatternSize> PatternOffsets(int axis) {
  std::array<double, kPatternSize> o{};
  for (int k = 0; k < kPatternSize; ++k) o[k] = kResidualPattern[k][axis];
  return o;
}
constexpr std::array<double, kPatternSize> kPatternX = PatternOffsets(0), kPatternY = PatternOffsets(1);

// The Huber energy of one point's pattern in one target (what EvaluatePhotometricBAPattern's
// residuals give, with the same bits), sampling intensities only: the candidate energies of
// the LM loop need no gradients.
bool PatternEnergy(const PinholeCamera& cam, const PhotometricBAFramePair& fp, const PyramidLevel& target,
                   const Eigen::Vector2d& pixel, double rho, const std::array<float, kPatternSize>& host_pattern,
                   double huber, double* energy) {
  const Eigen::Vector3d ray((pixel.x() - cam.cx()) / cam.fx(), (pixel.y() - cam.cy()) / cam.fy(), 1.0);
  Eigen::Vector2d u;
  if (!ProjectReferencePoint(cam, fp.T_t_h, ray, rho, &u)) return false;
  if (!target.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), kPatternRadius + 1.0f)) return false;
  // pattern_energy.h's kernel: the 8 pattern pixels as lanes doing the original's operations
  // (bilinear intensity at float(u + o_k) as PyramidLevel::InterpolateIntensity,
  // r = I - (ea (I_h - b_h) + b_t), Huber m (2 |r| - m)), summed in pattern order.
  double ref[kPatternSize];
  for (int k = 0; k < kPatternSize; ++k) {
    const double ih = host_pattern[k] - fp.b_h;
    ref[k] = fp.ea * ih + fp.b_t;
  }
  PatternEnergyArgs a;
  a.image = target.data[0].data();
  a.width = target.width;
  a.height = target.height;
  a.ox = kPatternX.data();
  a.oy = kPatternY.data();
  a.ref = ref;
  a.huber = huber;
  a.check_inside = false;  // the footprint is inside (checked above with border radius + 1)
  *energy = PatternHuberEnergy(a, u.x(), u.y());
  return true;
}

// Prefetches the rows of the bilinear footprint of a pattern centred at (x, y) in `img`
// (rows -r..r+1, columns -r..r+1, the first and last byte of each row); (x, y) inside with
// border kPatternRadius + 1. Changes no value.
inline void PrefetchFootprint(const PyramidLevel& img, double x, double y) {
#if defined(__GNUC__) || defined(__clang__)
  constexpr int r = static_cast<int>(kPatternRadius);
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  for (int dy = -r; dy <= r + 1; ++dy) {
    const Eigen::Vector3f* row = img.data.data() + static_cast<ptrdiff_t>(iy + dy) * img.width + ix;
    __builtin_prefetch(row - r);
    __builtin_prefetch(reinterpret_cast<const char*>(row + r + 2) - 1);
  }
#else
  (void)img, (void)x, (void)y;
#endif
}

// Software prefetch of the target rows point p's pattern will read in every target t with
// use(t) (the bilinear footprint, rows -r..r+1 and columns -r..r+1 around the projected
// centre, first and last byte of each row). The window's six level-0 images (4.3 MB each)
// do not stay in cache, so without it the first sample of every (point, target) waits on
// memory (perf: ~40% of Linearize's samples sat on that load). Issued one point ahead; it
// changes no value.
template <typename Use>
void PrefetchPattern(const PinholeCamera& cam, const std::vector<PhotometricBAFramePair>& fps,
                     const std::vector<PhotometricBAKeyframe>& kfs, const PhotometricBAPoint& p, double rho, Use&& use) {
#if defined(__GNUC__) || defined(__clang__)
  const int nk = static_cast<int>(kfs.size());
  const Eigen::Vector3d ray((p.pixel.x() - cam.cx()) / cam.fx(), (p.pixel.y() - cam.cy()) / cam.fy(), 1.0);
  for (int t = 0; t < nk; ++t) {
    if (t == p.host || !use(t)) continue;
    Eigen::Vector2d u;
    if (!ProjectReferencePoint(cam, fps[p.host * nk + t].T_t_h, ray, rho, &u)) continue;
    const PyramidLevel& img = *kfs[t].image;
    if (!img.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), kPatternRadius + 1.0f)) continue;
    PrefetchFootprint(img, u.x(), u.y());
  }
#else
  (void)cam, (void)fps, (void)kfs, (void)p, (void)rho, (void)use;
#endif
}

// A keyframe's Jacobian linearization point: the first estimate when it has one (and FEJ is
// on), else the current estimate.
const SE3& LinPose(const PhotometricBAKeyframe& k, bool fej) { return fej && k.has_lin ? k.lin_T_w_c : k.T_w_c; }
const AffineBrightness& LinBrightness(const PhotometricBAKeyframe& k, bool fej) {
  return fej && k.has_lin ? k.lin_brightness : k.brightness;
}

// Frame-pair table, index h * n + t, at the current estimates (lin = false) or at the
// Jacobians' linearization points.
std::vector<PhotometricBAFramePair> FramePairs(const std::vector<PhotometricBAKeyframe>& k, bool lin = false,
                                               bool fej = true) {
  const size_t n = k.size();
  std::vector<PhotometricBAFramePair> out(n * n);
  for (size_t h = 0; h < n; ++h) {
    for (size_t t = 0; t < n; ++t) {
      if (h == t) continue;
      out[h * n + t] = lin ? PhotometricBAFramePair(LinPose(k[h], fej), LinBrightness(k[h], fej), LinPose(k[t], fej),
                                                    LinBrightness(k[t], fej))
                           : PhotometricBAFramePair(k[h].T_w_c, k[h].brightness, k[t].T_w_c, k[t].brightness);
    }
  }
  return out;
}

std::vector<std::array<float, kPatternSize>> HostPatterns(const std::vector<PhotometricBAKeyframe>& kfs,
                                                          const std::vector<PhotometricBAPoint>& pts,
                                                          bool prefetch = false,
                                                          const std::vector<uint8_t>* use = nullptr) {
  // With `use`, only the points with use[i] are sampled (the others stay zero: a Linearize
  // with the same `use` does not read them).
  std::vector<std::array<float, kPatternSize>> out(pts.size());
  auto used = [&](size_t i) { return use == nullptr || (*use)[i] != 0; };
  // With `prefetch` (ba.prefetch) the host rows of the point kAhead later are prefetched (the
  // level-0 images do not stay in cache; perf on V1_02_s7.5 vio: 2.1 % -> 0.9 % of the run).
  // It changes no value.
  constexpr size_t kAhead = 8;
  for (size_t i = 0; i < pts.size(); ++i) {
#if defined(__GNUC__) || defined(__clang__)
    if (prefetch && i + kAhead < pts.size() && used(i + kAhead)) {
      const PhotometricBAPoint& q = pts[i + kAhead];
      const PyramidLevel& img = *kfs[q.host].image;
      const float qx = static_cast<float>(q.pixel.x()), qy = static_cast<float>(q.pixel.y());
      if (img.Inside(qx, qy, kPatternRadius + 1.0f)) PrefetchFootprint(img, qx, qy);
    }
#endif
    if (used(i)) out[i] = HostPattern(*kfs[pts[i].host].image, pts[i].pixel);
  }
  return out;
}

// Each point's host gradient energy (PatternGradientEnergy) for ba.min_target_gradient_ratio,
// once per call (the hosts' images and pixels do not change in it); empty when the test is
// off. With `use`, only those points (the others stay 0).
std::vector<double> HostGradientEnergies(const PhotometricBAOptions& options,
                                         const std::vector<PhotometricBAKeyframe>& kfs,
                                         const std::vector<PhotometricBAPoint>& pts,
                                         const std::vector<uint8_t>* use = nullptr) {
  if (!(options.min_target_gradient_ratio > 0.0)) return {};
  std::vector<double> out(pts.size(), 0.0);
  for (size_t i = 0; i < pts.size(); ++i) {
    if (use == nullptr || (*use)[i] != 0) out[i] = PatternGradientEnergy(*kfs[pts[i].host].image, pts[i].pixel);
  }
  return out;
}

using Matrix8d = Eigen::Matrix<double, 8, 8>;
using Vector8d = Eigen::Matrix<double, 8, 1>;

// One point projected into every target (its host excluded): in view with the pattern's
// footprint inside (EvaluatePhotometricBAPattern's test), the centre and its Jacobians.
struct TargetProjection {
  bool in = false;
  Eigen::Vector2d u;
  Matrix26 d_u_d_xi;
  Eigen::Vector2d d_u_d_rho;
  // The batched path only (ProjectionLanes with a linearization-point table): the
  // projection at the linearization points (ProjectReferencePoint's return, its Jacobians).
  bool lin_ok = false;
  Matrix26 d_u_d_xi_lin;
  Eigen::Vector2d d_u_d_rho_lin;
};

// The frame pairs' poses as AVX2 lanes for the batched projection: per host h, the
// components qx, qy, qz, qw (T_t_h's unit quaternion), tx, ty, tz of every target t in lanes
// t = 0 .. nk - 1, padded to a multiple of 4 with the identity (h == t: the identity too;
// such lanes are computed and ignored).
// Windows of up to kSmall keyframes keep the table in the object (no heap allocation).
struct PairPoseLanes {
  static constexpr int kSmall = 8;
  int nk = 0, stride = 0;
  std::array<double, kSmall * 7 * kSmall> small;
  std::vector<double> large;
  double* v = nullptr;  // [h][component][t]
  PairPoseLanes(const PairPoseLanes&) = delete;
  PairPoseLanes& operator=(const PairPoseLanes&) = delete;
  PairPoseLanes(const std::vector<PhotometricBAFramePair>& fps, int n) : nk(n), stride((n + 3) / 4 * 4) {
    const size_t size = static_cast<size_t>(nk) * 7 * stride;
    if (nk <= kSmall) {
      v = small.data();
    } else {
      large.resize(size);
      v = large.data();
    }
    for (int h = 0; h < nk; ++h) {
      for (int t = 0; t < stride; ++t) {
        double c[7] = {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0};
        if (t < nk && t != h) {
          const SE3& T = fps[h * nk + t].T_t_h;
          const Eigen::Quaterniond& q = T.rotation().quaternion();
          c[0] = q.x(), c[1] = q.y(), c[2] = q.z(), c[3] = q.w();
          c[4] = T.translation().x(), c[5] = T.translation().y(), c[6] = T.translation().z();
        }
        for (int k = 0; k < 7; ++k) v[(static_cast<size_t>(h) * 7 + k) * stride + t] = c[k];
      }
    }
  }
  const double* At(int h, int k) const { return v + (static_cast<size_t>(h) * 7 + k) * stride; }
};

// Projects point p (inverse depth rho) into every target of the frame pairs `fps` (current
// estimate); with `prefetch`, the footprint rows of every in-view target are prefetched
// (PrefetchPattern's rows). Linearize projects one point ahead and keeps the result.
void ProjectIntoTargets(const PinholeCamera& cam, const std::vector<PhotometricBAFramePair>& fps,
                        const std::vector<PhotometricBAKeyframe>& kfs, const PhotometricBAPoint& p, double rho,
                        bool prefetch, TargetProjection* out) {
  const int nk = static_cast<int>(kfs.size());
  const Eigen::Vector3d ray((p.pixel.x() - cam.cx()) / cam.fx(), (p.pixel.y() - cam.cy()) / cam.fy(), 1.0);
  for (int t = 0; t < nk; ++t) {
    if (t == p.host) continue;
    TargetProjection& o = out[t];
    const PyramidLevel& img = *kfs[t].image;
    o.in = ProjectReferencePoint(cam, fps[p.host * nk + t].T_t_h, ray, rho, &o.u, &o.d_u_d_xi, &o.d_u_d_rho) &&
           img.Inside(static_cast<float>(o.u.x()), static_cast<float>(o.u.y()), kPatternRadius + 1.0f);
#if defined(__GNUC__) || defined(__clang__)
    if (!o.in || !prefetch) continue;
    PrefetchFootprint(img, o.u.x(), o.u.y());
#endif
  }
}

#if defined(__GNUC__) && defined(__x86_64__)
#define DVIO_BA_PROJECT_AVX2 1
// ProjectReferencePoint (photometric_residual.cc) for the targets t = 4 g .. 4 g + 3 of host
// h, one per double lane: Eigen's quaternion rotation (uv = q x v, uv += uv, (v + w uv) +
// q x uv; each cross element a_i b_j - a_j b_i), X = R ray + rho t, the division, the
// projection, d u / d xi and d u / d rho, each with the scalar function's operations in its
// order and no FMA, so every lane has the scalar call's bits. ok[j]: X_z > 1e-9.
// u: [2][4], D: [12][4] (row major 2 x 6, the two zeros included), e: [2][4].
__attribute__((target("avx2"))) void ProjectLanesAvx2(const PinholeCamera& cam, const PairPoseLanes& poses, int h,
                                                      int g, const Eigen::Vector3d& ray, double rho, double* u,
                                                      double* D, double* e, int* ok) {
  const int o = 4 * g;
  const __m256d qx = _mm256_loadu_pd(poses.At(h, 0) + o), qy = _mm256_loadu_pd(poses.At(h, 1) + o);
  const __m256d qz = _mm256_loadu_pd(poses.At(h, 2) + o), qw = _mm256_loadu_pd(poses.At(h, 3) + o);
  const __m256d tx = _mm256_loadu_pd(poses.At(h, 4) + o), ty = _mm256_loadu_pd(poses.At(h, 5) + o);
  const __m256d tz = _mm256_loadu_pd(poses.At(h, 6) + o);
  const __m256d rx = _mm256_set1_pd(ray.x()), ry = _mm256_set1_pd(ray.y()), rz = _mm256_set1_pd(ray.z());
  const __m256d vr = _mm256_set1_pd(rho);
  // uv = q x ray, uv += uv
  __m256d uv0 = _mm256_sub_pd(_mm256_mul_pd(qy, rz), _mm256_mul_pd(qz, ry));
  __m256d uv1 = _mm256_sub_pd(_mm256_mul_pd(qz, rx), _mm256_mul_pd(qx, rz));
  __m256d uv2 = _mm256_sub_pd(_mm256_mul_pd(qx, ry), _mm256_mul_pd(qy, rx));
  uv0 = _mm256_add_pd(uv0, uv0);
  uv1 = _mm256_add_pd(uv1, uv1);
  uv2 = _mm256_add_pd(uv2, uv2);
  // R ray = (ray + w uv) + q x uv
  const __m256d o0 = _mm256_add_pd(_mm256_add_pd(rx, _mm256_mul_pd(qw, uv0)),
                                   _mm256_sub_pd(_mm256_mul_pd(qy, uv2), _mm256_mul_pd(qz, uv1)));
  const __m256d o1 = _mm256_add_pd(_mm256_add_pd(ry, _mm256_mul_pd(qw, uv1)),
                                   _mm256_sub_pd(_mm256_mul_pd(qz, uv0), _mm256_mul_pd(qx, uv2)));
  const __m256d o2 = _mm256_add_pd(_mm256_add_pd(rz, _mm256_mul_pd(qw, uv2)),
                                   _mm256_sub_pd(_mm256_mul_pd(qx, uv1), _mm256_mul_pd(qy, uv0)));
  const __m256d X0 = _mm256_add_pd(o0, _mm256_mul_pd(vr, tx));
  const __m256d X1 = _mm256_add_pd(o1, _mm256_mul_pd(vr, ty));
  const __m256d X2 = _mm256_add_pd(o2, _mm256_mul_pd(vr, tz));
  const __m256d in_front = _mm256_cmp_pd(X2, _mm256_set1_pd(1e-9), _CMP_GT_OQ);
  const __m256d iz = _mm256_div_pd(_mm256_set1_pd(1.0), X2);
  const __m256d mx = _mm256_mul_pd(X0, iz), my = _mm256_mul_pd(X1, iz);
  const __m256d fx = _mm256_set1_pd(cam.fx()), fy = _mm256_set1_pd(cam.fy());
  const __m256d nfx = _mm256_set1_pd(-cam.fx()), nfy = _mm256_set1_pd(-cam.fy());
  const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
  _mm256_storeu_pd(u, _mm256_add_pd(_mm256_mul_pd(fx, mx), _mm256_set1_pd(cam.cx())));
  _mm256_storeu_pd(u + 4, _mm256_add_pd(_mm256_mul_pd(fy, my), _mm256_set1_pd(cam.cy())));
  const __m256d q = _mm256_mul_pd(vr, iz);
  _mm256_storeu_pd(D + 0, _mm256_mul_pd(_mm256_mul_pd(nfx, mx), my));
  _mm256_storeu_pd(D + 4, _mm256_mul_pd(fx, _mm256_add_pd(one, _mm256_mul_pd(mx, mx))));
  _mm256_storeu_pd(D + 8, _mm256_mul_pd(nfx, my));
  _mm256_storeu_pd(D + 12, _mm256_mul_pd(fx, q));
  _mm256_storeu_pd(D + 16, zero);
  _mm256_storeu_pd(D + 20, _mm256_mul_pd(_mm256_mul_pd(nfx, q), mx));
  _mm256_storeu_pd(D + 24, _mm256_mul_pd(nfy, _mm256_add_pd(one, _mm256_mul_pd(my, my))));
  _mm256_storeu_pd(D + 28, _mm256_mul_pd(_mm256_mul_pd(fy, mx), my));
  _mm256_storeu_pd(D + 32, _mm256_mul_pd(fy, mx));
  _mm256_storeu_pd(D + 36, zero);
  _mm256_storeu_pd(D + 40, _mm256_mul_pd(fy, q));
  _mm256_storeu_pd(D + 44, _mm256_mul_pd(_mm256_mul_pd(nfy, q), my));
  _mm256_storeu_pd(e, _mm256_mul_pd(_mm256_mul_pd(fx, iz), _mm256_sub_pd(tx, _mm256_mul_pd(mx, tz))));
  _mm256_storeu_pd(e + 4, _mm256_mul_pd(_mm256_mul_pd(fy, iz), _mm256_sub_pd(ty, _mm256_mul_pd(my, tz))));
  const int m = _mm256_movemask_pd(in_front);
  for (int j = 0; j < 4; ++j) ok[j] = (m >> j) & 1;
}

// ProjectIntoTargets with ProjectLanesAvx2 (the same TargetProjection values where Linearize
// reads them: u and `in` for every target, the Jacobians of the targets in view); with `lin`
// (first-estimate Jacobians) also the projections at the linearization points of the pairs
// in view whose host or target has one (Linearize's FEJ test), the others' are not written.
void ProjectIntoTargetsBatched(const PinholeCamera& cam, const PairPoseLanes& poses, const PairPoseLanes* lin,
                               const std::vector<PhotometricBAKeyframe>& kfs, const PhotometricBAPoint& p,
                               double rho, bool prefetch, TargetProjection* out) {
  const int nk = static_cast<int>(kfs.size());
  const Eigen::Vector3d ray((p.pixel.x() - cam.cx()) / cam.fx(), (p.pixel.y() - cam.cy()) / cam.fy(), 1.0);
  alignas(32) double u[8], D[48], e[8];
  alignas(16) int ok[4];
  auto copy_jacobians = [&](int j, Matrix26* Dt, Eigen::Vector2d* et) {
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 6; ++c) (*Dt)(r, c) = D[(6 * r + c) * 4 + j];
    }
    *et = Eigen::Vector2d(e[j], e[4 + j]);
  };
  for (int g = 0; 4 * g < nk; ++g) {
    ProjectLanesAvx2(cam, poses, p.host, g, ray, rho, u, D, e, ok);
    bool need_lin = false;
    for (int j = 0; j < 4; ++j) {
      const int t = 4 * g + j;
      if (t >= nk || t == p.host) continue;
      TargetProjection& o = out[t];
      o.u = Eigen::Vector2d(u[j], u[4 + j]);
      const PyramidLevel& img = *kfs[t].image;
      o.in = ok[j] && img.Inside(static_cast<float>(o.u.x()), static_cast<float>(o.u.y()), kPatternRadius + 1.0f);
      if (!o.in) continue;
      copy_jacobians(j, &o.d_u_d_xi, &o.d_u_d_rho);
      need_lin = need_lin || (lin && (kfs[p.host].has_lin || kfs[t].has_lin));
      if (!prefetch) continue;
      PrefetchFootprint(img, o.u.x(), o.u.y());
    }
    if (!need_lin) continue;
    ProjectLanesAvx2(cam, *lin, p.host, g, ray, rho, u, D, e, ok);
    for (int j = 0; j < 4; ++j) {
      const int t = 4 * g + j;
      if (t >= nk || t == p.host || !out[t].in || !(kfs[p.host].has_lin || kfs[t].has_lin)) continue;
      out[t].lin_ok = ok[j] != 0;
      copy_jacobians(j, &out[t].d_u_d_xi_lin, &out[t].d_u_d_rho_lin);
    }
  }
}
#else
#define DVIO_BA_PROJECT_AVX2 0
#endif

// Optional parts of a linearization: inverse depths other than the points' own (a candidate
// step's), and the pairs over which to sum the candidate's energy as the intensity-only pass
// does (pair state 1 of the current linearization; a pair out of view costs outlier_energy),
// in the same (point, target) order.
struct LinearizeExtras {
  const std::vector<double>* rho = nullptr;
  const std::vector<uint8_t>* energy_pairs = nullptr;
  double energy_over_pairs = 0.0;  // output (with energy_pairs)
};

// One (point, target)'s pattern sums of the factored accumulation (Linearize's callback):
// out[0..3] gg (column-major), [4..5] gI, [6..7] g1, [8..9] g_res, [10] II, [11] I1, [12] S1,
// [13] Ir, [14] r1, [15] the Huber energy.
struct PatternSumArgs {
  const float* image;  // (I, dI/dx, dI/dy) per pixel
  int width;
  double ux, uy;
  const float* host;  // the 8 host intensities
  double ea, b_h, b_t;  // residual: current estimate
  double ea_lin, db_h;  // eih = ea_lin (ih + db_h)
  double huber;
};

#if defined(__GNUC__) && defined(__x86_64__)
#define DVIO_BA_SUMS_AVX2 1
// The callback's operations with the pattern pixels as lanes (bilinear per pixel in float as
// PyramidLevel::Interpolate, each at its own float(u + o_k); residual, weight, Huber and the
// 16 products in double, no FMA), then each sum added in pattern order from 0, as the
// callback's += do (4 x 4 transposes give one pixel's 4 products per register).
__attribute__((target("avx2"))) void PatternSumsAvx2(const PatternSumArgs& a, double out[16]) {
  __m128 S[kPatternSize];
  const int w = a.width;
  for (int k = 0; k < kPatternSize; ++k) {
    const float x = static_cast<float>(a.ux + kPatternX[k]), y = static_cast<float>(a.uy + kPatternY[k]);
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const float* p = a.image + 3 * (static_cast<ptrdiff_t>(iy) * w + ix);
    const float* q = p + 3 * w;
    // Four floats from a 3-float pixel: the fourth (the next pixel's I) is unused; the
    // border (kPatternRadius + 1) keeps every read inside the image.
    __m128 v = _mm_mul_ps(_mm_set1_ps((1 - dx) * (1 - dy)), _mm_loadu_ps(p));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps(dx * (1 - dy)), _mm_loadu_ps(p + 3)));
    v = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps((1 - dx) * dy), _mm_loadu_ps(q)));
    S[k] = _mm_add_ps(v, _mm_mul_ps(_mm_set1_ps(dx * dy), _mm_loadu_ps(q + 3)));
  }
  _MM_TRANSPOSE4_PS(S[0], S[1], S[2], S[3]);
  _MM_TRANSPOSE4_PS(S[4], S[5], S[6], S[7]);
  const __m256d v_k = _mm256_set1_pd(a.huber), one = _mm256_set1_pd(1.0), two = _mm256_set1_pd(2.0);
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d acc[4] = {_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd()};
  for (int h = 0; h < 2; ++h) {
    const __m256d I = _mm256_cvtps_pd(S[4 * h]), gx = _mm256_cvtps_pd(S[4 * h + 1]), gy = _mm256_cvtps_pd(S[4 * h + 2]);
    const __m256d ih = _mm256_sub_pd(_mm256_cvtps_pd(_mm_loadu_ps(a.host + 4 * h)), _mm256_set1_pd(a.b_h));
    const __m256d r =
        _mm256_sub_pd(I, _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(a.ea), ih), _mm256_set1_pd(a.b_t)));
    const __m256d ar = _mm256_andnot_pd(sign, r);
    const __m256d small = _mm256_cmp_pd(ar, v_k, _CMP_LE_OQ);
    const __m256d wt = _mm256_blendv_pd(_mm256_div_pd(v_k, ar), one, small);
    const __m256d ep = _mm256_blendv_pd(_mm256_mul_pd(v_k, _mm256_sub_pd(_mm256_mul_pd(two, ar), v_k)),
                                        _mm256_mul_pd(r, r), small);
    const __m256d eih = _mm256_mul_pd(_mm256_set1_pd(a.ea_lin), _mm256_add_pd(ih, _mm256_set1_pd(a.db_h)));
    const __m256d wg0 = _mm256_mul_pd(wt, gx), wg1 = _mm256_mul_pd(wt, gy);
    const __m256d weih = _mm256_mul_pd(wt, eih), wr = _mm256_mul_pd(wt, r);
    __m256d Q[16] = {_mm256_mul_pd(wg0, gx),  _mm256_mul_pd(wg1, gx),   _mm256_mul_pd(wg0, gy),
                     _mm256_mul_pd(wg1, gy),  _mm256_mul_pd(wg0, eih),  _mm256_mul_pd(wg1, eih),
                     wg0,                     wg1,                      _mm256_mul_pd(wg0, r),
                     _mm256_mul_pd(wg1, r),   _mm256_mul_pd(weih, eih), weih,
                     wt,                      _mm256_mul_pd(wr, eih),   wr,
                     ep};
    for (int g = 0; g < 4; ++g) {
      // 4 x 4 transpose: T[j] = (Q[4g][j], Q[4g+1][j], Q[4g+2][j], Q[4g+3][j]) for pixel 4h + j.
      const __m256d t0 = _mm256_unpacklo_pd(Q[4 * g], Q[4 * g + 1]), t1 = _mm256_unpackhi_pd(Q[4 * g], Q[4 * g + 1]);
      const __m256d t2 = _mm256_unpacklo_pd(Q[4 * g + 2], Q[4 * g + 3]);
      const __m256d t3 = _mm256_unpackhi_pd(Q[4 * g + 2], Q[4 * g + 3]);
      const __m256d T0 = _mm256_permute2f128_pd(t0, t2, 0x20), T1 = _mm256_permute2f128_pd(t1, t3, 0x20);
      const __m256d T2 = _mm256_permute2f128_pd(t0, t2, 0x31), T3 = _mm256_permute2f128_pd(t1, t3, 0x31);
      acc[g] = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(_mm256_add_pd(acc[g], T0), T1), T2), T3);
    }
  }
  for (int g = 0; g < 4; ++g) _mm256_storeu_pd(out + 4 * g, acc[g]);
}


// One used (point, target) pair's share of Linearize's sums (ba.pair_kernel), the scalar
// block's operations as AVX2 lanes, no FMA. Every output element is the same expression as
// in the Eigen code it replaces, where each inner product of length 2 has a single order
// (x0 y0 + x1 y1):
//   tmp = D^T gg, M_66 = tmp D, D^T gI, D^T g1, D^T g_res, gg_e = gg e_rho, c_6 = D^T gg_e,
//   c6 = gI . e_rho, c7 = g1 . e_rho; M_pair += M, v_pair += v (element by element);
//   Hcr host += Adj^T c_6 in Eigen's (SSE2 build) order per element i,
//   (p0 + (p2 + p4)) + (p1 + (p3 + p5)) with p_k = Adj(k, i) c_k (here with lanes over i,
//   from the rows of Adj: adj_rows = Adj^T column-major); host [6] += c6, [7] += ea c7;
//   Hcr target -= c; hrr += e_rho . gg_e, grr += g_res . e_rho.
// D: the 2 x 6 column-major d u / d xi; gg: 2 x 2 column-major.
struct PairKernelArgs {
  const double* D;
  const double* e_rho;
  const double* gg;
  const double* gI;
  const double* g1;
  const double* g_res;
  double II, I1, S1, Ir, r1;
  const double* adj_rows;  // Adj^T, column-major (column k = row k of Adj)
  double ea_lin;
};

__attribute__((target("avx2"))) void AccumulatePairAvx2(const PairKernelArgs& a, double* Mp, double* vp, double* col_h,
                                                        double* col_t, double* hrr, double* grr) {
  const double* D = a.D;
  const __m256d l0 = _mm256_loadu_pd(D), l1 = _mm256_loadu_pd(D + 4);
  const __m256d d0 = _mm256_permute4x64_pd(_mm256_unpacklo_pd(l0, l1), 0xD8);  // D(0, 0..3)
  const __m256d d1 = _mm256_permute4x64_pd(_mm256_unpackhi_pd(l0, l1), 0xD8);  // D(1, 0..3)
  const __m128d l2 = _mm_loadu_pd(D + 8), l3 = _mm_loadu_pd(D + 10);
  const __m128d d0h = _mm_unpacklo_pd(l2, l3), d1h = _mm_unpackhi_pd(l2, l3);  // D(0 / 1, 4..5)
  // x0 D(0, i) + x1 D(1, i) for i = 0..3 (lo) and 4..5 (hi) (macros: a lambda would not get
  // the function's target).
#define DVIO_LIN_LO(x0, x1) _mm256_add_pd(_mm256_mul_pd(d0, _mm256_set1_pd(x0)), _mm256_mul_pd(d1, _mm256_set1_pd(x1)))
#define DVIO_LIN_HI(x0, x1) _mm_add_pd(_mm_mul_pd(d0h, _mm_set1_pd(x0)), _mm_mul_pd(d1h, _mm_set1_pd(x1)))
  const double* gg = a.gg;
  const __m256d t0 = DVIO_LIN_LO(gg[0], gg[1]), t1 = DVIO_LIN_LO(gg[2], gg[3]);  // columns of D^T gg
  const __m128d t0h = DVIO_LIN_HI(gg[0], gg[1]), t1h = DVIO_LIN_HI(gg[2], gg[3]);
  const __m256d gI_lo = DVIO_LIN_LO(a.gI[0], a.gI[1]), g1_lo = DVIO_LIN_LO(a.g1[0], a.g1[1]);
  const __m128d gI_hi = DVIO_LIN_HI(a.gI[0], a.gI[1]), g1_hi = DVIO_LIN_HI(a.g1[0], a.g1[1]);
  alignas(32) double dgI[8], dg1[8];
  _mm256_store_pd(dgI, gI_lo);
  _mm_store_pd(dgI + 4, gI_hi);
  _mm256_store_pd(dg1, g1_lo);
  _mm_store_pd(dg1 + 4, g1_hi);
  for (int j = 0; j < 6; ++j) {
    const __m256d sj0 = _mm256_set1_pd(D[2 * j]), sj1 = _mm256_set1_pd(D[2 * j + 1]);
    const __m256d m_lo = _mm256_add_pd(_mm256_mul_pd(t0, sj0), _mm256_mul_pd(t1, sj1));
    const __m128d m_hi = _mm_add_pd(_mm_mul_pd(t0h, _mm256_castpd256_pd128(sj0)),
                                    _mm_mul_pd(t1h, _mm256_castpd256_pd128(sj1)));
    double* m = Mp + 8 * j;
    _mm256_storeu_pd(m, _mm256_add_pd(_mm256_loadu_pd(m), m_lo));
    _mm_storeu_pd(m + 4, _mm_add_pd(_mm_loadu_pd(m + 4), m_hi));
    m[6] += dgI[j];
    m[7] += dg1[j];
  }
  _mm256_storeu_pd(Mp + 48, _mm256_add_pd(_mm256_loadu_pd(Mp + 48), gI_lo));
  _mm_storeu_pd(Mp + 52, _mm_add_pd(_mm_loadu_pd(Mp + 52), gI_hi));
  Mp[54] += a.II;
  Mp[55] += a.I1;
  _mm256_storeu_pd(Mp + 56, _mm256_add_pd(_mm256_loadu_pd(Mp + 56), g1_lo));
  _mm_storeu_pd(Mp + 60, _mm_add_pd(_mm_loadu_pd(Mp + 60), g1_hi));
  Mp[62] += a.I1;
  Mp[63] += a.S1;
  _mm256_storeu_pd(vp, _mm256_add_pd(_mm256_loadu_pd(vp), DVIO_LIN_LO(a.g_res[0], a.g_res[1])));
  _mm_storeu_pd(vp + 4, _mm_add_pd(_mm_loadu_pd(vp + 4), DVIO_LIN_HI(a.g_res[0], a.g_res[1])));
  vp[6] += a.Ir;
  vp[7] += a.r1;
  const double* e = a.e_rho;
  const double gge0 = gg[0] * e[0] + gg[2] * e[1], gge1 = gg[1] * e[0] + gg[3] * e[1];
  const __m256d c_lo = DVIO_LIN_LO(gge0, gge1);
  const __m128d c_hi = DVIO_LIN_HI(gge0, gge1);
  const double c6 = a.gI[0] * e[0] + a.gI[1] * e[1], c7 = a.g1[0] * e[0] + a.g1[1] * e[1];
  // c[4..7] as one register built from registers (a 32-byte load over the three smaller
  // stores of c[4..5], c6, c7 would miss the store forwarding).
  const __m256d c_47 = _mm256_insertf128_pd(_mm256_castpd128_pd256(c_hi), _mm_set_pd(c7, c6), 1);
  alignas(32) double c[8];
  _mm256_store_pd(c, c_lo);
  _mm256_store_pd(c + 4, c_47);
  const double* R = a.adj_rows;
  __m256d P_lo[6];
  __m128d P_hi[6];
  for (int k = 0; k < 6; ++k) {
    P_lo[k] = _mm256_mul_pd(_mm256_loadu_pd(R + 6 * k), _mm256_set1_pd(c[k]));
    P_hi[k] = _mm_mul_pd(_mm_loadu_pd(R + 6 * k + 4), _mm_set1_pd(c[k]));
  }
  const __m256d o_lo = _mm256_add_pd(_mm256_add_pd(P_lo[0], _mm256_add_pd(P_lo[2], P_lo[4])),
                                     _mm256_add_pd(P_lo[1], _mm256_add_pd(P_lo[3], P_lo[5])));
  const __m128d o_hi =
      _mm_add_pd(_mm_add_pd(P_hi[0], _mm_add_pd(P_hi[2], P_hi[4])), _mm_add_pd(P_hi[1], _mm_add_pd(P_hi[3], P_hi[5])));
  _mm256_storeu_pd(col_h, _mm256_add_pd(_mm256_loadu_pd(col_h), o_lo));
  _mm_storeu_pd(col_h + 4, _mm_add_pd(_mm_loadu_pd(col_h + 4), o_hi));
  col_h[6] += c6;
  col_h[7] += a.ea_lin * c7;
  _mm256_storeu_pd(col_t, _mm256_sub_pd(_mm256_loadu_pd(col_t), c_lo));
  _mm256_storeu_pd(col_t + 4, _mm256_sub_pd(_mm256_loadu_pd(col_t + 4), c_47));
  *hrr += e[0] * gge0 + e[1] * gge1;
  *grr += a.g_res[0] * e[0] + a.g_res[1] * e[1];
#undef DVIO_LIN_LO
#undef DVIO_LIN_HI
}

#else
#define DVIO_BA_SUMS_AVX2 0
#endif

// Prefetches the n doubles at p (a column of Hcr about to be zeroed and summed into) for
// writing.
inline void PrefetchColumnForWrite(const double* p, int n) {
  for (int j = 0; j < n; j += 8) __builtin_prefetch(p + j, 1, 3);
  if (n > 0) __builtin_prefetch(p + n - 1, 1, 3);
}

// The factored accumulation of the window's normal equations (see
// LinearizePhotometricWindow).
void Linearize(const PinholeCamera& camera, const PhotometricBAOptions& options,
               const std::vector<PhotometricBAKeyframe>& kfs, const std::vector<PhotometricBAPoint>& pts,
               const std::vector<std::array<float, kPatternSize>>& host_pattern,
               const std::vector<double>& host_gradient, const std::vector<uint8_t>& use,
               PhotometricWindowSystem* sys, LinearizeExtras* extras = nullptr) {
  const int nk = static_cast<int>(kfs.size());
  const int dim = kKf * nk;
  const size_t np = pts.size();
  const double k_huber = options.huber_threshold;
  bool fej = false;
  for (const PhotometricBAKeyframe& k : kfs) fej = fej || (options.first_estimate_jacobians && k.has_lin);
  sys->H.setZero(dim, dim);
  sys->g.setZero(dim);
  // Hcr's columns are zeroed point by point in the loop below, right before they are summed
  // into (a setZero of the whole ~1 MB here left the early columns out of cache by the time
  // their point came; the same zeros either way).
  sys->Hcr.resize(dim, static_cast<Eigen::Index>(np));
  sys->Hrr.assign(np, 0.0);
  sys->gr.assign(np, 0.0);
  sys->point_energy.assign(np, 0.0);
  sys->pair.assign(np * nk, 0);
  sys->energy = 0.0;
  const std::vector<PhotometricBAFramePair> fps = FramePairs(kfs);
  const std::vector<PhotometricBAFramePair> fls = fej ? FramePairs(kfs, true, true) : fps;
  std::vector<Matrix8d> M_pair(static_cast<size_t>(nk * nk), Matrix8d::Zero());
  std::vector<Vector8d> v_pair(static_cast<size_t>(nk * nk), Vector8d::Zero());
  auto rho_of = [&](size_t i) { return extras && extras->rho ? (*extras->rho)[i] : pts[i].idepth; };
  const std::vector<uint8_t>* energy_pairs = extras ? extras->energy_pairs : nullptr;
  double e_pairs = 0.0;
#if DVIO_BA_SUMS_AVX2
  const bool use_avx2 = options.simd != SimdMode::kOff && CpuHasAvx2();
#else
  const bool use_avx2 = false;
#endif
  // The projections of point i (cur) and of the next point (next, computed one point ahead
  // while its rows are prefetched).
  std::vector<TargetProjection> cur(nk), next(nk);
  size_t next_for = np;  // the point `next` holds (np: none)
#if DVIO_BA_PROJECT_AVX2
  const bool batched = use_avx2 && options.batched_projection;
#else
  const bool batched = false;
#endif
#if DVIO_BA_SUMS_AVX2
  const bool pair_kernel = use_avx2 && options.pair_kernel;
#endif
  // pair_kernel: Adj^T of every (host, target)'s linearization-point pair, column-major (its
  // columns are the rows of Adj); on the stack for windows of up to 8 keyframes (no heap
  // allocation), else on the heap.
  constexpr size_t kLocalPairs = 64;
  std::array<Matrix6d, kLocalPairs> adj_rows_local;
  std::vector<Matrix6d> adj_rows_heap;
  Matrix6d* adj_rows = adj_rows_local.data();
#if DVIO_BA_SUMS_AVX2
  if (pair_kernel) {
    if (fls.size() > kLocalPairs) {
      adj_rows_heap.resize(fls.size());
      adj_rows = adj_rows_heap.data();
    }
    for (size_t j = 0; j < fls.size(); ++j) adj_rows[j] = fls[j].adj.transpose();
  }
#endif
  std::optional<PairPoseLanes> pose_lanes, lin_lanes;
  if (batched) {
    pose_lanes.emplace(fps, nk);
    if (fej) lin_lanes.emplace(fls, nk);
  }
  auto project = [&](size_t j, bool prefetch, TargetProjection* out) {
#if DVIO_BA_PROJECT_AVX2
    if (batched) {
      ProjectIntoTargetsBatched(camera, *pose_lanes, fej ? &*lin_lanes : nullptr, kfs, pts[j], rho_of(j), prefetch,
                                out);
      return;
    }
#endif
    ProjectIntoTargets(camera, fps, kfs, pts[j], rho_of(j), prefetch, out);
  };
  for (size_t i = 0; i < np; ++i) {
    sys->Hcr.col(static_cast<Eigen::Index>(i)).setZero();
    if (i + 1 < np) PrefetchColumnForWrite(sys->Hcr.data() + static_cast<ptrdiff_t>(i + 1) * dim, dim);
    if (!use.empty() && !use[i]) continue;
    if (next_for == i) {
      cur.swap(next);
    } else {
      project(i, false, cur.data());
    }
    // The next point that is used (with a sparse `use`, as the marginalization's, the
    // prefetch goes to the point processed next, not to the next index).
    size_t j = i + 1;
    while (j < np && !use.empty() && !use[j]) ++j;
    next_for = np;
    if (j < np) {
      project(j, options.prefetch, next.data());
      next_for = j;
    }
    const PhotometricBAPoint& p = pts[i];
    const double rho = rho_of(i);
    const Eigen::Vector3d ray((p.pixel.x() - camera.cx()) / camera.fx(), (p.pixel.y() - camera.cy()) / camera.fy(),
                              1.0);
    double hrr = 0.0, grr = 0.0, e_point = 0.0;
    const double host_variance = options.contrast_outlier_ratio > 0.0 ? PatternVariance(host_pattern[i]) : 0.0;
    for (int t = 0; t < nk; ++t) {
      if (t == p.host) continue;
      uint8_t& state = sys->pair[i * nk + t];
      const PhotometricBAFramePair& fp = fps[p.host * nk + t];  // residual: current estimate
      const PhotometricBAFramePair& fl = fls[p.host * nk + t];  // Jacobians: linearization points
      // Factored accumulation (DSO): with j = [grad^T D (6), ea ih, 1] (D = d u / d xi
      // shared by the pattern) the residual's Jacobian is J_host = P j, J_target = -j,
      // P = diag(Adj(T_t_h)^T, 1, ea); sums over the pattern are kept in the image
      // gradient space and mapped through D once per (point, target). With first-estimate
      // Jacobians D, d u / d rho, Adj, ea and ih come from the linearization points, the
      // residual and the image gradient from the current estimate.
      const TargetProjection& proj = cur[t];
      Matrix26 D = proj.d_u_d_xi;
      Eigen::Vector2d e_rho = proj.d_u_d_rho;
      Eigen::Matrix2d gg = Eigen::Matrix2d::Zero();
      Eigen::Vector2d gI = Eigen::Vector2d::Zero(), g1 = Eigen::Vector2d::Zero(), g_res = Eigen::Vector2d::Zero();
      double II = 0.0, I1 = 0.0, S1 = 0.0, Ir = 0.0, r1 = 0.0, ep = 0.0;
      const double db_h = fp.b_h - fl.b_h;
      const bool in = proj.in;
      if (in && use_avx2) {
        PatternSumArgs sa;
        sa.image = kfs[t].image->data[0].data();
        sa.width = kfs[t].image->width;
        sa.ux = proj.u.x();
        sa.uy = proj.u.y();
        sa.host = host_pattern[i].data();
        sa.ea = fp.ea;
        sa.b_h = fp.b_h;
        sa.b_t = fp.b_t;
        sa.ea_lin = fl.ea;
        sa.db_h = db_h;
        sa.huber = k_huber;
        double q[16];
#if DVIO_BA_SUMS_AVX2
        PatternSumsAvx2(sa, q);
#endif
        gg << q[0], q[2], q[1], q[3];
        gI << q[4], q[5];
        g1 << q[6], q[7];
        g_res << q[8], q[9];
        II = q[10];
        I1 = q[11];
        S1 = q[12];
        Ir = q[13];
        r1 = q[14];
        ep = q[15];
      } else if (in) {
        SamplePhotometricBAPattern(
            fp, *kfs[t].image, proj.u, host_pattern[i], [&](int, double r, const Eigen::Vector2d& grad, double ih) {
              const double a = std::abs(r);
              const double w = a <= k_huber ? 1.0 : k_huber / a;
              ep += HuberEnergy(r, k_huber);
              const double eih = fl.ea * (ih + db_h);
              const Eigen::Vector2d wg = w * grad;
              gg.noalias() += wg * grad.transpose();
              gI += wg * eih;
              g1 += wg;
              g_res += wg * r;
              II += w * eih * eih;
              I1 += w * eih;
              S1 += w;
              Ir += w * r * eih;
              r1 += w * r;
            });
      }
      if (energy_pairs && (*energy_pairs)[i * nk + t] == 1) e_pairs += in ? ep : options.outlier_energy;
      // Outlier: energy above the bound, or a flat target (gg's trace: sum of w |grad|^2).
      const double target_gradient = gg.trace();
      state = !in ? 0
                  : (ep > PairOutlierEnergy(options, fp.ea, host_variance) ||
                             target_gradient < options.min_target_gradient ||
                             (!host_gradient.empty() &&
                              target_gradient < options.min_target_gradient_ratio * fp.ea * fp.ea * host_gradient[i])
                         ? 2
                         : 1);
      if (state != 1) continue;
      if (fej && (kfs[p.host].has_lin || kfs[t].has_lin)) {
        if (batched) {
          if (proj.lin_ok) {
            D = proj.d_u_d_xi_lin;
            e_rho = proj.d_u_d_rho_lin;
          }
        } else {
          Eigen::Vector2d u_lin;
          Matrix26 D_lin;
          Eigen::Vector2d e_lin;
          if (ProjectReferencePoint(camera, fl.T_t_h, ray, rho, &u_lin, &D_lin, &e_lin)) {
            D = D_lin;
            e_rho = e_lin;
          }
        }
      }
      e_point += ep;
#if DVIO_BA_SUMS_AVX2
      if (pair_kernel) {
        PairKernelArgs ka;
        ka.D = D.data();
        ka.e_rho = e_rho.data();
        ka.gg = gg.data();
        ka.gI = gI.data();
        ka.g1 = g1.data();
        ka.g_res = g_res.data();
        ka.II = II;
        ka.I1 = I1;
        ka.S1 = S1;
        ka.Ir = Ir;
        ka.r1 = r1;
        ka.adj_rows = adj_rows[p.host * nk + t].data();
        ka.ea_lin = fl.ea;
        double* col = sys->Hcr.data() + static_cast<ptrdiff_t>(i) * dim;
        AccumulatePairAvx2(ka, M_pair[p.host * nk + t].data(), v_pair[p.host * nk + t].data(), col + kKf * p.host,
                           col + kKf * t, &hrr, &grr);
        continue;
      }
#endif
      const Eigen::Matrix<double, 6, 2> Dt = D.transpose();
      Matrix8d M;
      M.topLeftCorner<6, 6>().noalias() = Dt * gg * D;
      M.block<6, 1>(0, 6).noalias() = Dt * gI;
      M.block<6, 1>(0, 7).noalias() = Dt * g1;
      M(6, 6) = II;
      M(6, 7) = I1;
      M(7, 7) = S1;
      M.bottomLeftCorner<2, 6>() = M.topRightCorner<6, 2>().transpose();
      M(7, 6) = I1;
      Vector8d v;
      v.head<6>().noalias() = Dt * g_res;
      v[6] = Ir;
      v[7] = r1;
      Vector8d c;  // sum w J_rho j
      const Eigen::Vector2d gg_e = gg * e_rho;
      c.head<6>().noalias() = Dt * gg_e;
      c[6] = gI.dot(e_rho);
      c[7] = g1.dot(e_rho);
      M_pair[p.host * nk + t] += M;
      v_pair[p.host * nk + t] += v;
      auto col = sys->Hcr.col(static_cast<Eigen::Index>(i));
      const int bh = p.host;
      col.segment<6>(kKf * bh).noalias() += fl.adj.transpose() * c.head<6>();
      col[kKf * bh + 6] += c[6];
      col[kKf * bh + 7] += fl.ea * c[7];
      col.segment<kKf>(kKf * t) -= c;
      hrr += e_rho.dot(gg_e);
      grr += g_res.dot(e_rho);
    }
    sys->Hrr[i] = hrr;
    sys->gr[i] = grr;
    sys->point_energy[i] = e_point;
    sys->energy += e_point;
  }
  if (extras) extras->energy_over_pairs = e_pairs;
  // Keyframe blocks, once per (host, target): H_hh += P M P^T, H_ht += -P M, H_tt += M.
  for (int h = 0; h < nk; ++h) {
    for (int t = 0; t < nk; ++t) {
      if (h == t) continue;
      const Matrix8d& M = M_pair[h * nk + t];
      const Vector8d& v = v_pair[h * nk + t];
      const PhotometricBAFramePair& fl = fls[h * nk + t];
      Matrix8d P = Matrix8d::Zero();
      P.topLeftCorner<6, 6>() = fl.adj.transpose();
      P(6, 6) = 1.0;
      P(7, 7) = fl.ea;
      const Matrix8d PM = P * M;
      sys->H.block<kKf, kKf>(kKf * h, kKf * h).noalias() += PM * P.transpose();
      sys->g.segment<kKf>(kKf * h).noalias() += P * v;
      sys->H.block<kKf, kKf>(kKf * h, kKf * t) -= PM;
      sys->H.block<kKf, kKf>(kKf * t, kKf * h) -= PM.transpose();
      sys->H.block<kKf, kKf>(kKf * t, kKf * t) += M;
      sys->g.segment<kKf>(kKf * t) -= v;
    }
  }
}

// Window index of each keyframe id.
std::map<int, int> IndexOfId(const std::vector<PhotometricBAKeyframe>& kfs) {
  std::map<int, int> out;
  for (size_t i = 0; i < kfs.size(); ++i) out[kfs[i].id] = static_cast<int>(i);
  return out;
}

// Window indices of the prior's variables (pairs of pose and affine key per keyframe).
std::vector<int> PriorBlocks(const MarginalPriorFactor& prior, const std::vector<PhotometricBAKeyframe>& kfs) {
  const std::map<int, int> index = IndexOfId(kfs);
  std::vector<int> blocks;
  const std::vector<Key>& keys = prior.keys();
  if (keys.size() % 2 != 0) throw std::invalid_argument("photometric prior: keys are not (pose, affine) pairs");
  for (size_t j = 0; j < keys.size(); j += 2) {
    const int id = static_cast<int>(keys[j].index());
    const auto it = index.find(id);
    if (keys[j] != PhotometricPoseKey(id) || keys[j + 1] != PhotometricAffineKey(id) || it == index.end()) {
      throw std::invalid_argument("photometric prior: keyframe " + std::to_string(id) + " is not in the window");
    }
    blocks.push_back(it->second);
  }
  return blocks;
}

Values PriorValues(const std::vector<Key>& keys, const std::vector<PhotometricBAKeyframe>& kfs,
                   const std::vector<int>& blocks, bool lin) {
  Values v;
  for (size_t j = 0; j < blocks.size(); ++j) {
    const PhotometricBAKeyframe& k = kfs[blocks[j]];
    const SE3& T = lin ? k.lin_T_w_c : k.T_w_c;
    const AffineBrightness& ab = lin ? k.lin_brightness : k.brightness;
    v.Insert(keys[2 * j], T);
    v.Insert(keys[2 * j + 1], Eigen::Vector2d(ab.a, ab.b));
  }
  return v;
}

// r = S Local(x0, x) + r0 at the keyframes' current estimates.
Eigen::VectorXd PriorResidual(const MarginalPriorFactor& prior, const std::vector<PhotometricBAKeyframe>& kfs,
                              const std::vector<int>& blocks) {
  Eigen::VectorXd r(prior.rank());
  prior.EvaluateUnwhitened(PriorValues(prior.keys(), kfs, blocks, false), r.data(), nullptr);
  return r;
}

// Tangent of `current` relative to `initial` in the update's convention
// (current = initial (Exp(dtheta), dp)).
Eigen::Matrix<double, 6, 1> PoseDelta(const SE3& initial, const SE3& current) {
  const SE3 d = initial.inverse() * current;
  Eigen::Matrix<double, 6, 1> x;
  x.head<3>() = d.rotation().Log();
  x.tail<3>() = d.translation();
  return x;
}

// S += sum_e alpha_e u_e u_e^T on the lower triangle of the n x n column-major S (n % 4 == 0;
// u_e = column idx[e] of the n-row column-major U), exactly as Eigen's rankUpdate point by
// point computes it: every element (r, c), r >= c, adds (alpha_e u_e[c]) u_e[r] for e in
// order, without FMA. The elements are updated in 4 x 4 tiles held in registers over all the
// points instead of a pass over the triangle per point (the strictly upper elements of the
// diagonal tiles get the same sums; the caller mirrors the lower triangle over them).
// LowerRankUpdates over the points e0 <= e < e1.
DVIO_BA_CLONES
void LowerRankUpdatesRange(double* S, int n, const double* U, const int* idx, const double* alpha, int e0, int e1) {
  for (int c0 = 0; c0 < n; c0 += 4) {
    for (int r0 = c0; r0 < n; r0 += 4) {
      double acc[4][4];
      for (int j = 0; j < 4; ++j) {
        for (int q = 0; q < 4; ++q) acc[j][q] = S[static_cast<ptrdiff_t>(c0 + j) * n + r0 + q];
      }
      for (int e = e0; e < e1; ++e) {
        const double* u = U + static_cast<ptrdiff_t>(idx[e]) * n;
        const double a = alpha[e];
        for (int j = 0; j < 4; ++j) {
          const double s = a * u[c0 + j];
          for (int q = 0; q < 4; ++q) acc[j][q] += s * u[r0 + q];
        }
      }
      for (int j = 0; j < 4; ++j) {
        for (int q = 0; q < 4; ++q) S[static_cast<ptrdiff_t>(c0 + j) * n + r0 + q] = acc[j][q];
      }
    }
  }
}

#if DVIO_BA_SUMS_AVX2
// One point's share of a 4-column x 8-row tile (a0: rows r0 .. r0 + 3, a1: r0 + 4 .. r0 + 7 of
// columns c0 .. c0 + 3): s = alpha u[c0 .. c0 + 3] as one product, a[j] += s_j u[rows], no FMA.
__attribute__((target("avx2"), always_inline)) inline void AddPointToTile8(const double* u, double alpha, int c0,
                                                                           int r0, __m256d* a0, __m256d* a1) {
  const __m256d sc = _mm256_mul_pd(_mm256_set1_pd(alpha), _mm256_loadu_pd(u + c0));
  const __m256d x0 = _mm256_loadu_pd(u + r0), x1 = _mm256_loadu_pd(u + r0 + 4);
  const __m256d s0 = _mm256_permute4x64_pd(sc, 0x00), s1 = _mm256_permute4x64_pd(sc, 0x55);
  const __m256d s2 = _mm256_permute4x64_pd(sc, 0xAA), s3 = _mm256_permute4x64_pd(sc, 0xFF);
  a0[0] = _mm256_add_pd(a0[0], _mm256_mul_pd(s0, x0));
  a1[0] = _mm256_add_pd(a1[0], _mm256_mul_pd(s0, x1));
  a0[1] = _mm256_add_pd(a0[1], _mm256_mul_pd(s1, x0));
  a1[1] = _mm256_add_pd(a1[1], _mm256_mul_pd(s1, x1));
  a0[2] = _mm256_add_pd(a0[2], _mm256_mul_pd(s2, x0));
  a1[2] = _mm256_add_pd(a1[2], _mm256_mul_pd(s2, x1));
  a0[3] = _mm256_add_pd(a0[3], _mm256_mul_pd(s3, x0));
  a1[3] = _mm256_add_pd(a1[3], _mm256_mul_pd(s3, x1));
}

// The same for a 4-column x 4-row tile (rows r0 .. r0 + 3), where the triangle has 4 rows left.
__attribute__((target("avx2"), always_inline)) inline void AddPointToTile4(const double* u, double alpha, int c0,
                                                                           int r0, __m256d* a0) {
  const __m256d sc = _mm256_mul_pd(_mm256_set1_pd(alpha), _mm256_loadu_pd(u + c0));
  const __m256d x0 = _mm256_loadu_pd(u + r0);
  a0[0] = _mm256_add_pd(a0[0], _mm256_mul_pd(_mm256_permute4x64_pd(sc, 0x00), x0));
  a0[1] = _mm256_add_pd(a0[1], _mm256_mul_pd(_mm256_permute4x64_pd(sc, 0x55), x0));
  a0[2] = _mm256_add_pd(a0[2], _mm256_mul_pd(_mm256_permute4x64_pd(sc, 0xAA), x0));
  a0[3] = _mm256_add_pd(a0[3], _mm256_mul_pd(_mm256_permute4x64_pd(sc, 0xFF), x0));
}

// LowerRankUpdatesRange's element operations as AVX2 intrinsics (no FMA): tiles of 4
// columns x 8 rows (4 where the triangle has only 4 rows left); s = alpha_e u_e[c0 .. c0 + 3]
// as one product, each s_j broadcast and times the tile's rows of u_e, added in point order.
// The tiles cover the same elements as the 4 x 4 tiles (and nothing else).
__attribute__((target("avx2"))) void LowerRankUpdatesRangeAvx2(double* S, int n, const double* U, const int* idx,
                                                               const double* alpha, int e0, int e1) {
  for (int c0 = 0; c0 < n; c0 += 4) {
    double* col[4] = {S + static_cast<ptrdiff_t>(c0) * n, S + static_cast<ptrdiff_t>(c0 + 1) * n,
                      S + static_cast<ptrdiff_t>(c0 + 2) * n, S + static_cast<ptrdiff_t>(c0 + 3) * n};
    int r0 = c0;
    for (; r0 + 8 <= n; r0 += 8) {
      __m256d a0[4], a1[4];
      for (int j = 0; j < 4; ++j) {
        a0[j] = _mm256_loadu_pd(col[j] + r0);
        a1[j] = _mm256_loadu_pd(col[j] + r0 + 4);
      }
      for (int e = e0; e < e1; ++e) AddPointToTile8(U + static_cast<ptrdiff_t>(idx[e]) * n, alpha[e], c0, r0, a0, a1);
      for (int j = 0; j < 4; ++j) {
        _mm256_storeu_pd(col[j] + r0, a0[j]);
        _mm256_storeu_pd(col[j] + r0 + 4, a1[j]);
      }
    }
    if (r0 < n) {  // 4 rows left
      __m256d a0[4];
      for (int j = 0; j < 4; ++j) a0[j] = _mm256_loadu_pd(col[j] + r0);
      for (int e = e0; e < e1; ++e) AddPointToTile4(U + static_cast<ptrdiff_t>(idx[e]) * n, alpha[e], c0, r0, a0);
      for (int j = 0; j < 4; ++j) _mm256_storeu_pd(col[j] + r0, a0[j]);
    }
  }
}

// ba.sparse_schur: LowerRankUpdatesRangeAvx2's updates with the terms that are zero left
// out. A point's Hcr column u has a zero 8-row block for every keyframe that is neither its
// host nor a target of a used pair (measured on V1_02_s7.5 vio: 28 % of the blocks, 42 % of
// the block pairs). For (r, c) with u[c] = 0 or u[r] = 0 (u and alpha finite) the term
// (alpha u[c]) u[r] is +-0, and acc + (+-0) = acc for every acc but -0; the triangle's
// elements never are -0 (H and every partial sum start from +0 and are sums of terms: a sum
// is -0 only when both operands are), so leaving the term out changes no bit. A point with a
// non-finite entry or alpha keeps every term. Tiles: for each 4-column group its rows in
// 8-row blocks aligned with the keyframe blocks (a 4-row tile first where the group starts
// mid-block), each over the list of the chunk's points whose column block and row block are
// both nonzero, in point order. nb = n / 8 blocks; `lists` holds nb * nb * (e1 - e0) ints.
__attribute__((target("avx2"))) void LowerRankUpdatesRangeSparseAvx2(double* S, int n, const double* U,
                                                                     const int* idx, const double* alpha, int e0,
                                                                     int e1, int* lists) {
  const int nb = n / 8, cap = e1 - e0;
  int count[16 * 16];
  uint32_t mask[256];
  for (int i = 0; i < nb * nb; ++i) count[i] = 0;
  for (int e = e0; e < e1; ++e) {
    const double* u = U + static_cast<ptrdiff_t>(idx[e]) * n;
    uint32_t m = 0;
    bool finite = std::isfinite(alpha[e]);
    for (int b = 0; b < nb; ++b) {
      const __m256d x0 = _mm256_loadu_pd(u + 8 * b), x1 = _mm256_loadu_pd(u + 8 * b + 4);
      // Nonzero: any lane != 0 (NaN counts as nonzero); finite: x - x == 0 in every lane.
      const __m256d z = _mm256_setzero_pd();
      const int nz = _mm256_movemask_pd(_mm256_cmp_pd(x0, z, _CMP_NEQ_UQ)) |
                     _mm256_movemask_pd(_mm256_cmp_pd(x1, z, _CMP_NEQ_UQ));
      const int fin = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_sub_pd(x0, x0), z, _CMP_EQ_OQ)) &
                      _mm256_movemask_pd(_mm256_cmp_pd(_mm256_sub_pd(x1, x1), z, _CMP_EQ_OQ));
      finite = finite && fin == 0xF;
      if (nz != 0) m |= 1u << b;
    }
    mask[e - e0] = finite ? m : (1u << nb) - 1;
  }
  for (int bc = 0; bc < nb; ++bc) {
    for (int br = bc; br < nb; ++br) {
      const uint32_t both = (1u << bc) | (1u << br);
      int* list = lists + (bc * nb + br) * cap;
      int k = 0;
      for (int e = e0; e < e1; ++e) {
        list[k] = e;
        k += (mask[e - e0] & both) == both;
      }
      count[bc * nb + br] = k;
    }
  }
  for (int c0 = 0; c0 < n; c0 += 4) {
    double* col[4] = {S + static_cast<ptrdiff_t>(c0) * n, S + static_cast<ptrdiff_t>(c0 + 1) * n,
                      S + static_cast<ptrdiff_t>(c0 + 2) * n, S + static_cast<ptrdiff_t>(c0 + 3) * n};
    const int bc = c0 / 8;
    int r0 = c0;
    if (c0 % 8 == 4) {  // the 4 rows left of the column group's own block
      const int* list = lists + (bc * nb + bc) * cap;
      const int cnt = count[bc * nb + bc];
      __m256d a0[4];
      for (int j = 0; j < 4; ++j) a0[j] = _mm256_loadu_pd(col[j] + r0);
      for (int k = 0; k < cnt; ++k) {
        const int e = list[k];
        AddPointToTile4(U + static_cast<ptrdiff_t>(idx[e]) * n, alpha[e], c0, r0, a0);
      }
      for (int j = 0; j < 4; ++j) _mm256_storeu_pd(col[j] + r0, a0[j]);
      r0 += 4;
    }
    for (; r0 < n; r0 += 8) {
      const int br = r0 / 8;
      const int* list = lists + (bc * nb + br) * cap;
      const int cnt = count[bc * nb + br];
      __m256d a0[4], a1[4];
      for (int j = 0; j < 4; ++j) {
        a0[j] = _mm256_loadu_pd(col[j] + r0);
        a1[j] = _mm256_loadu_pd(col[j] + r0 + 4);
      }
      for (int k = 0; k < cnt; ++k) {
        const int e = list[k];
        AddPointToTile8(U + static_cast<ptrdiff_t>(idx[e]) * n, alpha[e], c0, r0, a0, a1);
      }
      for (int j = 0; j < 4; ++j) {
        _mm256_storeu_pd(col[j] + r0, a0[j]);
        _mm256_storeu_pd(col[j] + r0 + 4, a1[j]);
      }
    }
  }
}
#endif

// The points are taken in chunks of `chunk` (0: all in one), every tile updated over a chunk
// before the next chunk (its columns stay in cache across the tiles); each element still
// adds its points in order. `avx2`: LowerRankUpdatesRangeAvx2 (when the CPU has it).
// With b (n entries): after a chunk's tiles, b -= beta_e u_e for the chunk's points in order
// (b[r] - u_e[r] beta_e per element, as Eigen's `b -= u * beta`), while their columns are in
// cache (a separate pass over all columns before).
// `sparse` (with avx2, n % 8 == 0, n <= 128): LowerRankUpdatesRangeSparseAvx2, its lists in
// *lists (resized as needed; kept by the caller, no allocation once grown).
void LowerRankUpdates(double* S, int n, const double* U, const int* idx, const double* alpha, int m, int chunk,
                      bool avx2, double* b = nullptr, const double* beta = nullptr, bool sparse = false,
                      std::vector<int>* lists = nullptr) {
  if (chunk <= 0) chunk = std::max(m, 1);
#if DVIO_BA_SUMS_AVX2
  avx2 = avx2 && CpuHasAvx2();
  sparse = sparse && avx2 && lists != nullptr && n % 8 == 0 && n <= 128 && chunk <= 256;
  if (sparse) {
    const size_t need = static_cast<size_t>(n / 8) * (n / 8) * std::min(chunk, std::max(m, 1));
    if (lists->size() < need) lists->resize(need);
  }
#else
  avx2 = false;
  sparse = false;
#endif
  for (int e0 = 0; e0 < m; e0 += chunk) {
    const int e1 = std::min(m, e0 + chunk);
#if DVIO_BA_SUMS_AVX2
    if (sparse) {
      LowerRankUpdatesRangeSparseAvx2(S, n, U, idx, alpha, e0, e1, lists->data());
    } else if (avx2) {
      LowerRankUpdatesRangeAvx2(S, n, U, idx, alpha, e0, e1);
    } else {
      LowerRankUpdatesRange(S, n, U, idx, alpha, e0, e1);
    }
#else
    LowerRankUpdatesRange(S, n, U, idx, alpha, e0, e1);
#endif
    if (b == nullptr) continue;
    for (int e = e0; e < e1; ++e) {
      const double* u = U + static_cast<ptrdiff_t>(idx[e]) * n;
      const double be = beta[e];
      for (int r = 0; r < n; ++r) b[r] -= u[r] * be;
    }
  }
}

// The window BA as a trust-region problem over [the free keyframes' dtheta, dp, a, b (right
// increment T <- T (Exp(dtheta), dp)); the point inverse depths (clamped to [min_idepth,
// max_idepth] after the step)]. Its linear solve is the Schur-reduced system: the inverse
// depths (diagonal block, + idepth_hessian_offset) eliminated, the keyframe system solved by
// LDLT, the gauge projected out of the keyframe step, the inverse depths back-substituted.
class PhotometricWindowProblem final : public TrustRegionProblem {
 public:
  struct Context {
    const PhotometricBAOptions& options;
    std::vector<PhotometricBAKeyframe>& kfs;
    std::vector<PhotometricBAPoint>& pts;
    const PhotometricWindowSystem& sys;  // the last linearization (filled by `linearize`)
    const Eigen::MatrixXd& H;             // its free-keyframe block (with the priors)
    const Eigen::VectorXd& g;
    const Eigen::MatrixXd& Hcr;
    const Eigen::MatrixXd& N;             // gauge directions (project_gauge)
    const Eigen::MatrixXd& A;
    const Eigen::MatrixXd& Arows;
    int fixed, dim, off;
    bool project_gauge;
    std::function<double()> linearize;
    // The candidate's energy (slot: the minimizer's candidate slot, 0 or 1).
    std::function<double(const std::vector<PhotometricBAKeyframe>&, const std::vector<double>&, int slot)> energy_of;
    std::function<void(int slot)> accepted;  // before the next `linearize`
  };
  explicit PhotometricWindowProblem(Context ctx) : c_(std::move(ctx)), np_(c_.pts.size()) {}
  double last_accepted_energy() const { return accepted_energy_; }

  int NumParameters() const override { return c_.dim + static_cast<int>(np_); }
  double Linearize() override {
    const double E = c_.linearize();
    b_.resize(NumParameters());
    b_.head(c_.dim) = -c_.g;
    for (size_t i = 0; i < np_; ++i) b_(c_.dim + static_cast<Eigen::Index>(i)) = -c_.sys.gr[i];
    return E;
  }
  const Eigen::VectorXd& Rhs() const override { return b_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override {
    d->resize(NumParameters());
    d->head(c_.dim) = c_.H.diagonal();
    for (size_t i = 0; i < np_; ++i) (*d)(c_.dim + static_cast<Eigen::Index>(i)) = c_.sys.Hrr[i];
  }
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* dx, double* residual_dot,
                   IterationSummary* it) override {
    // D = diag(H) (Scaling::kDiagonal): H_ii + lambda H_ii as the product H_ii (1 + lambda).
    const double f = damping ? 1.0 + it->lambda : 1.0;
    const int dim = c_.dim;
    const PhotometricWindowSystem& sys = c_.sys;
    *residual_dot = 0;
    S_ = c_.H;
    Eigen::VectorXd bs = rhs.head(dim);
    for (int d = 0; d < dim; ++d) S_(d, d) *= f;
    hrr_d_.resize(np_);
    const bool tiled = c_.options.tiled_schur && dim % 4 == 0;
    schur_points_.clear();
    schur_alpha_.clear();
    schur_beta_.clear();
    for (size_t i = 0; i < np_; ++i) {
      const Eigen::Index k = dim + static_cast<Eigen::Index>(i);
      hrr_d_[i] = sys.Hrr[i] * f + c_.options.idepth_hessian_offset;
      if (sys.Hrr[i] <= 0.0) continue;
      const auto col = c_.Hcr.col(static_cast<Eigen::Index>(i));
      if (tiled) {
        // bs -= col * (rhs(k) / hrr_d) chunk by chunk inside LowerRankUpdates.
        schur_points_.push_back(static_cast<int>(i));
        schur_alpha_.push_back(-1.0 / hrr_d_[i]);
        schur_beta_.push_back(rhs(k) / hrr_d_[i]);
      } else {
        S_.selfadjointView<Eigen::Lower>().rankUpdate(col, -1.0 / hrr_d_[i]);
        bs -= col * (rhs(k) / hrr_d_[i]);
      }
    }
    if (tiled) {
      LowerRankUpdates(S_.data(), dim, c_.Hcr.data(), schur_points_.data(), schur_alpha_.data(),
                       static_cast<int>(schur_points_.size()), c_.options.schur_chunk_points,
                       c_.options.simd != SimdMode::kOff, bs.data(), schur_beta_.data(), c_.options.sparse_schur,
                       &schur_lists_);
    }
    S_ = S_.selfadjointView<Eigen::Lower>();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(dim);
    if (dim > 0) x = S_.ldlt().solve(bs);
    if (!x.allFinite()) return false;
    if (c_.project_gauge) {
      if (c_.options.anchor_oldest_pose) {
        x -= c_.N * c_.A.fullPivLu().solve(c_.Arows * x);
      } else {
        x -= c_.N * (c_.N.transpose() * x);  // DSO: orthogonalize x after solving
      }
    }
    dx->resize(NumParameters());
    dx->head(dim) = x;
    for (size_t i = 0; i < np_; ++i) {
      const Eigen::Index k = dim + static_cast<Eigen::Index>(i);
      (*dx)(k) = sys.Hrr[i] > 0.0 ? (rhs(k) - c_.Hcr.col(static_cast<Eigen::Index>(i)).dot(x)) / hrr_d_[i] : 0.0;
    }
    return true;
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    std::vector<PhotometricBAKeyframe>& trial = trial_[slot];
    std::vector<double>& rho = rho_[slot];
    trial = c_.kfs;
    for (int f = c_.fixed; f < static_cast<int>(trial.size()); ++f) {
      const auto x = step.segment<kKf>(kKf * f - c_.off);
      trial[f].T_w_c = c_.kfs[f].T_w_c.Retract(x.head<6>());  // the graph retraction
      trial[f].brightness.a += x[6];
      trial[f].brightness.b += x[7];
    }
    rho.resize(np_);
    for (size_t i = 0; i < np_; ++i) {
      rho[i] = std::clamp(c_.pts[i].idepth + step(c_.dim + static_cast<Eigen::Index>(i)), c_.options.min_idepth,
                          c_.options.max_idepth);
    }
    return energy_[slot] = c_.energy_of(trial, rho, slot);
  }
  void AcceptCandidate(int slot) override {
    c_.accepted(slot);
    c_.kfs.swap(trial_[slot]);
    for (size_t i = 0; i < np_; ++i) c_.pts[i].idepth = rho_[slot][i];
    accepted_energy_ = energy_[slot];
  }
  double StateNorm() const override { return 0.0; }

 private:
  Context c_;
  const size_t np_;
  Eigen::VectorXd b_;
  Eigen::MatrixXd S_;
  std::vector<double> hrr_d_;
  std::vector<int> schur_points_;  // tiled_schur: the points eliminated, in order
  std::vector<double> schur_alpha_;  // and their -1 / (damped H_rr)
  std::vector<double> schur_beta_;   // and their rhs / (damped H_rr)
  std::vector<int> schur_lists_;     // sparse_schur: the per-block-pair point lists of a chunk
  std::vector<PhotometricBAKeyframe> trial_[2];
  std::vector<double> rho_[2];
  double energy_[2] = {0.0, 0.0};
  double accepted_energy_ = 0.0;
};

}  // namespace

TrustRegionOptions PhotometricBATrustRegionOptions(const PhotometricBAOptions& options) {
  TrustRegionOptions o = MultiplicativeLmOptions({.max_iterations = options.max_iterations,
                                                  .initial_lambda = options.lambda_initial,
                                                  .lambda_decrease = options.lambda_decrease,
                                                  .lambda_increase = options.lambda_increase,
                                                  .min_lambda = options.lambda_min,
                                                  .max_lambda = options.lambda_max});
  // An accepted step that gains less than min_relative_decrease of the energy ends the run.
  o.function_tolerance = options.min_relative_decrease;
  return o;
}

PhotometricWindowSystem LinearizePhotometricWindow(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                                   const std::vector<PhotometricBAKeyframe>& keyframes,
                                                   const std::vector<PhotometricBAPoint>& points,
                                                   const std::vector<uint8_t>& use) {
  PhotometricWindowSystem sys;
  Linearize(camera, options, keyframes, points, HostPatterns(keyframes, points),
            HostGradientEnergies(options, keyframes, points, use.empty() ? nullptr : &use), use, &sys);
  return sys;
}

double AddPhotometricPrior(const MarginalPriorFactor& prior, const std::vector<PhotometricBAKeyframe>& kfs,
                           Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  const std::vector<int> blocks = PriorBlocks(prior, kfs);
  const Eigen::VectorXd r = PriorResidual(prior, kfs, blocks);
  const Eigen::MatrixXd& Hp = prior.CachedHessian();
  const Eigen::VectorXd gp = prior.sqrt_information().transpose() * r;
  for (size_t a = 0; a < blocks.size(); ++a) {
    g->segment<kKf>(kKf * blocks[a]) += gp.segment<kKf>(kKf * a);
    for (size_t b = 0; b < blocks.size(); ++b) {
      H->block<kKf, kKf>(kKf * blocks[a], kKf * blocks[b]) += Hp.block<kKf, kKf>(kKf * a, kKf * b);
    }
  }
  return r.squaredNorm();
}

Eigen::MatrixXd PhotometricGaugeDirections(const std::vector<PhotometricBAKeyframe>& kfs,
                                           const std::vector<PhotometricBAPoint>* points,
                                           bool at_linearization_points) {
  const int nk = static_cast<int>(kfs.size());
  const int np = points ? static_cast<int>(points->size()) : 0;
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(kKf * nk + np, 7);
  for (int k = 0; k < nk; ++k) {
    const SE3& T = LinPose(kfs[k], at_linearization_points);
    const Eigen::Matrix3d Rt = T.rotation().matrix().transpose();
    const Eigen::Vector3d p = T.translation();
    // World-frame rotation w: R <- Exp(w) R, p <- Exp(w) p (right tangent: R^T w,
    // R^T (w x p)); translation v: p <- p + v (R^T v); scale s: p <- (1 + s) p (R^T p).
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(j);
      N.block<3, 1>(kKf * k, j) = Rt * e;
      N.block<3, 1>(kKf * k + 3, j) = Rt * e.cross(p);
      N.block<3, 1>(kKf * k + 3, 3 + j) = Rt * e;
    }
    N.block<3, 1>(kKf * k + 3, 6) = Rt * p;
  }
  for (int i = 0; i < np; ++i) N(kKf * nk + i, 6) = -(*points)[i].idepth;  // rho <- rho / (1 + s)
  return N;
}

PhotometricBASummary RunPhotometricBA(const PinholeCamera& camera, const PhotometricBAOptions& options,
                                      std::vector<PhotometricBAKeyframe>* keyframes_io,
                                      std::vector<PhotometricBAPoint>* points_io, const MarginalPriorFactor* prior) {
  PhotometricBASummary summary;
  std::vector<PhotometricBAKeyframe>& kfs = *keyframes_io;
  std::vector<PhotometricBAPoint>& pts = *points_io;
  const int nk = static_cast<int>(kfs.size());
  if (nk < 2 || pts.empty()) return summary;
  // With marginalization the gauge is free once the window has a prior; before its first
  // marginalization the oldest keyframe is held fixed (what DSO's strong prior on its first
  // frame does).
  const bool free_gauge = options.marginalize && prior != nullptr;
  const int fixed = free_gauge ? 0 : options.marginalize ? 1 : std::clamp(options.fixed_keyframes, 1, nk);
  const int nfree = nk - fixed;
  const int dim = kKf * nfree, off = kKf * fixed;
  const bool project_gauge = free_gauge && options.project_gauge;
  const std::vector<std::array<float, kPatternSize>> host_pattern = HostPatterns(kfs, pts, options.prefetch);
  const std::vector<double> host_gradient = HostGradientEnergies(options, kfs, pts);
  std::vector<int> prior_blocks;
  if (prior) prior_blocks = PriorBlocks(*prior, kfs);

  std::vector<SE3> initial_T;  // the values before this call (for the priors)
  std::vector<AffineBrightness> initial_ab;
  for (const PhotometricBAKeyframe& k : kfs) {
    initial_T.push_back(k.T_w_c);
    initial_ab.push_back(k.brightness);
  }
  auto prior_energy = [&](const std::vector<PhotometricBAKeyframe>& k) {
    double e = 0.0;
    for (int f = fixed; f < nk; ++f) {
      e += options.pose_prior_weight * PoseDelta(initial_T[f], k[f].T_w_c).squaredNorm();
      const double da = k[f].brightness.a - initial_ab[f].a, db = k[f].brightness.b - initial_ab[f].b;
      e += options.brightness_prior_weight * (da * da + db * db);
    }
    if (prior) e += PriorResidual(*prior, k, prior_blocks).squaredNorm();
    return e;
  };
  PhotometricWindowSystem sys;
  // fused_candidates: each candidate slot's linearization, and the slot whose candidate was
  // accepted (its linearization is the next one; -1: none).
  PhotometricWindowSystem candidate_sys[2];
  int accepted_slot = -1;
  // Energy over the pairs of the last linearization (leaving the image costs outlier_energy).
  auto energy_of = [&](const std::vector<PhotometricBAKeyframe>& k, const std::vector<double>& rho, int slot) {
    if (options.fused_candidates) {
      LinearizeExtras extras;
      extras.rho = &rho;
      extras.energy_pairs = &sys.pair;
      Linearize(camera, options, k, pts, host_pattern, host_gradient, {}, &candidate_sys[slot], &extras);
      return extras.energy_over_pairs + prior_energy(k);
    }
    const std::vector<PhotometricBAFramePair> fps = FramePairs(k);
    double e = 0.0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (options.prefetch && i + 1 < pts.size()) {
        const uint8_t* next = &sys.pair[(i + 1) * nk];
        PrefetchPattern(camera, fps, k, pts[i + 1], rho[i + 1], [next](int t) { return next[t] == 1; });
      }
      for (int t = 0; t < nk; ++t) {
        if (sys.pair[i * nk + t] != 1) continue;
        double ep = 0.0;
        const bool in =
            options.simd == SimdMode::kOff
                ? EvaluatePhotometricBAPattern(
                      camera, fps[pts[i].host * nk + t], *k[t].image, pts[i].pixel, rho[i], host_pattern[i], nullptr,
                      nullptr,
                      [&](int, double r, const Eigen::Vector2d&, double) { ep += HuberEnergy(r, options.huber_threshold); })
                : PatternEnergy(camera, fps[pts[i].host * nk + t], *k[t].image, pts[i].pixel, rho[i], host_pattern[i],
                                options.huber_threshold, &ep);
        e += in ? ep : options.outlier_energy;
      }
    }
    return e + prior_energy(k);
  };

  Eigen::MatrixXd H, Hcr, N, A, Arows;
  Eigen::VectorXd g;
  // Linearizes at the current keyframes / depths and decides the pairs again (DSO
  // re-evaluates its residuals' in/outlier state at every linearization); returns the
  // energy over the used pairs plus the priors.
  auto linearize = [&]() {
    if (accepted_slot >= 0) {
      // The accepted candidate was linearized at exactly these keyframes and inverse depths.
      std::swap(sys, candidate_sys[accepted_slot]);
      accepted_slot = -1;
    } else {
      Linearize(camera, options, kfs, pts, host_pattern, host_gradient, {}, &sys);
    }
    if (prior) AddPhotometricPrior(*prior, kfs, &sys.H, &sys.g);
    H = sys.H.bottomRightCorner(dim, dim);
    g = sys.g.tail(dim);
    if (off == 0) {
      // All keyframes free: Hcr is the whole of sys.Hcr. Its storage is taken instead of
      // copied (~1 MB per linearization); sys.Hcr is not read again before the next
      // Linearize refills it (the same buffers circulate, no allocation).
      Hcr.swap(sys.Hcr);
    } else {
      Hcr = sys.Hcr.bottomRows(dim);
    }
    // Priors towards the values before this call.
    for (int f = fixed; f < nk; ++f) {
      const int o = kKf * f - off;
      const Eigen::Matrix<double, 6, 1> d = PoseDelta(initial_T[f], kfs[f].T_w_c);
      for (int j = 0; j < 6; ++j) {
        H(o + j, o + j) += options.pose_prior_weight;
        g[o + j] += options.pose_prior_weight * d[j];
      }
      H(o + 6, o + 6) += options.brightness_prior_weight;
      H(o + 7, o + 7) += options.brightness_prior_weight;
      g[o + 6] += options.brightness_prior_weight * (kfs[f].brightness.a - initial_ab[f].a);
      g[o + 7] += options.brightness_prior_weight * (kfs[f].brightness.b - initial_ab[f].b);
    }
    if (project_gauge) {
      N = PhotometricGaugeDirections(kfs, nullptr, options.first_estimate_jacobians);
      if (options.anchor_oldest_pose) {
        // The gauge component that keeps the oldest keyframe's pose and leaves no step along
        // the scale direction: rows [its 6 pose dims; the scale direction].
        A.resize(7, 7);
        A.topRows(6) = N.topRows(6);
        A.row(6) = N.col(6).transpose() * N;
        Arows.resize(7, N.rows());
        Arows.setZero();
        Arows.topLeftCorner(6, 6).setIdentity();
        Arows.row(6) = N.col(6).transpose();
      } else {
        // Orthonormal basis of the gauge directions (Householder QR): minimum-norm steps.
        N = Eigen::HouseholderQR<Eigen::MatrixXd>(N).householderQ() * Eigen::MatrixXd::Identity(N.rows(), N.cols());
      }
    }
    return sys.energy + prior_energy(kfs);
  };

  double E = 0.0;
  const size_t np = pts.size();
  PhotometricWindowProblem::Context ctx{options, kfs, pts, sys, H, g, Hcr, N, A, Arows,
                                        fixed, dim, off, project_gauge, linearize, energy_of,
                                        [&](int slot) { accepted_slot = options.fused_candidates ? slot : -1; }};
  PhotometricWindowProblem problem(ctx);
  const TrustRegionSummary s = TrustRegionMinimizer(PhotometricBATrustRegionOptions(options)).Minimize(&problem);
  summary.initial_energy = s.initial_cost;
  summary.iterations = static_cast<int>(s.iterations.size());
  for (const IterationSummary& it : s.iterations) summary.accepted += it.step_accepted;
  // The energy of the last accepted step over its pairs (what the loop compared), not its
  // re-linearization's.
  E = !s.iterations.empty() && s.iterations.back().step_accepted ? problem.last_accepted_energy() : s.final_cost;
  // Per-point outputs at the solution (the loops linearized after their last accepted step).
  for (size_t i = 0; i < np; ++i) {
    PhotometricBAPoint& p = pts[i];
    p.hessian = sys.Hrr[i];
    p.energy = sys.point_energy[i];
    p.num_pairs = 0;
    p.num_outlier_pairs = 0;
    for (int t = 0; t < nk; ++t) {
      p.num_pairs += sys.pair[i * nk + t] == 1;
      p.num_outlier_pairs += sys.pair[i * nk + t] == 2;
    }
    summary.num_pairs += p.num_pairs;
    summary.num_outlier_pairs += p.num_outlier_pairs;
  }
  summary.final_energy = E;
  return summary;
}

namespace {

#if DVIO_BA_SUMS_AVX2
// H(r, c) -= (u_r u_c) / h over the keyframe blocks (8 rows) of u that have a nonzero entry
// (nz), four rows per AVX2 step: the products, the division and the subtraction of Eigen's
// H -= u u^T / h per element (see SubtractPointOuterProducts for the skipped blocks).
__attribute__((target("avx2"))) void SubtractOuterOverAvx2(double* H, int n, const double* u, double h,
                                                           const uint8_t* nz) {
  const __m256d vh = _mm256_set1_pd(h);
  for (int bc = 0; bc < n / kKf; ++bc) {
    if (!nz[bc]) continue;
    for (int c = kKf * bc; c < kKf * bc + kKf; ++c) {
      const __m256d uc = _mm256_set1_pd(u[c]);
      double* col = H + static_cast<ptrdiff_t>(c) * n;
      for (int br = 0; br < n / kKf; ++br) {
        if (!nz[br]) continue;
        for (int r = kKf * br; r < kKf * br + kKf; r += 4) {
          const __m256d q = _mm256_div_pd(_mm256_mul_pd(_mm256_loadu_pd(u + r), uc), vh);
          _mm256_storeu_pd(col + r, _mm256_sub_pd(_mm256_loadu_pd(col + r), q));
        }
      }
    }
  }
}
#endif

// The marginalized points out of the keyframe system: H -= u u^T / H_rr, g -= u (g_r / H_rr)
// per point (u its Hcr column) in point order, as Eigen's expressions compute them
// (element (r, c): H - (u_r u_c) / H_rr). With `fast` (simd auto on an AVX2 CPU) the H update
// is SubtractOuterOverAvx2 and skips the keyframe blocks where u is zero: there u_r u_c /
// H_rr is +-0 and H - (+-0) = H for every H that is not -0 (checked once: sums started from
// +0 never give -0, and the subtraction keeps it so); points with a non-finite u or H_rr take
// Eigen's update (0 inf would be NaN).
void SubtractPointOuterProducts(const PhotometricWindowSystem& sys, const std::vector<uint8_t>& marg, bool fast,
                                Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  const int n = static_cast<int>(H->rows());
#if DVIO_BA_SUMS_AVX2
  fast = fast && CpuHasAvx2() && n % kKf == 0 && H->cols() == n;
  for (Eigen::Index k = 0; fast && k < H->size(); ++k) fast = !(H->data()[k] == 0.0 && std::signbit(H->data()[k]));
#else
  fast = false;
#endif
  std::vector<uint8_t> nz(static_cast<size_t>(n / kKf));
  for (size_t i = 0; i < marg.size(); ++i) {
    if (!marg[i]) continue;
    const auto c = sys.Hcr.col(static_cast<Eigen::Index>(i));
    const double h = sys.Hrr[i];
    bool done = false;
#if DVIO_BA_SUMS_AVX2
    if (fast && std::isfinite(h) && c.allFinite()) {
      for (int b = 0; b < n / kKf; ++b) nz[b] = !c.segment<kKf>(kKf * b).isZero(0.0);
      SubtractOuterOverAvx2(H->data(), n, c.data(), h, nz.data());
      done = true;
    }
#endif
    if (!done) H->noalias() -= c * c.transpose() / h;
    g->noalias() -= c * (sys.gr[i] / h);
  }
}

}  // namespace

PhotometricMarginalization MarginalizePhotometricKeyframe(const PinholeCamera& camera,
                                                          const PhotometricBAOptions& options, int leaving,
                                                          std::vector<PhotometricBAKeyframe>* keyframes_io,
                                                          const std::vector<PhotometricBAPoint>& pts,
                                                          const std::vector<uint8_t>& out_of_view,
                                                          const MarginalPriorFactor* prior) {
  std::vector<PhotometricBAKeyframe>& kfs = *keyframes_io;
  const int nk = static_cast<int>(kfs.size());
  if (leaving < 0 || leaving >= nk) {
    throw std::invalid_argument("MarginalizePhotometricKeyframe: no keyframe " + std::to_string(leaving));
  }
  if (!out_of_view.empty() && out_of_view.size() != pts.size()) {
    throw std::invalid_argument("MarginalizePhotometricKeyframe: out_of_view has the wrong size");
  }
  PhotometricMarginalization out;
  out.fate.assign(pts.size(), PointFate::kKept);
  // Points that leave: hosted by the leaving keyframe, or out of view of the incoming one.
  std::vector<uint8_t> leaves(pts.size(), 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].host < 0 || pts[i].host >= nk) throw std::invalid_argument("MarginalizePhotometricKeyframe: bad host");
    leaves[i] = pts[i].host == leaving || (options.marginalize_out_of_view && !out_of_view.empty() && out_of_view[i]);
  }
  PhotometricWindowSystem sys;
  // Only the leaving points are linearized (here and below, marg is a subset of leaves).
  const std::vector<std::array<float, kPatternSize>> host_pattern = HostPatterns(kfs, pts, options.prefetch, &leaves);
  const std::vector<double> host_gradient = HostGradientEnergies(options, kfs, pts, &leaves);
  Linearize(camera, options, kfs, pts, host_pattern, host_gradient, leaves, &sys);
  // Fates: enough used pairs (DSO's isInlierNew) -> marginalized, else dropped.
  std::vector<uint8_t> marg(pts.size(), 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!leaves[i]) continue;
    int used = 0;
    for (int t = 0; t < nk; ++t) used += sys.pair[i * nk + t] == 1;
    const bool ok = used >= options.min_pairs_to_marginalize && sys.Hrr[i] > 0.0;
    out.fate[i] = ok ? PointFate::kMarginalized : PointFate::kDropped;
    marg[i] = ok;
    ++(ok ? out.num_marginalized : out.num_dropped);
  }
  // The marginalized points' residuals (dropped points' residuals are discarded).
  if (out.num_dropped > 0) Linearize(camera, options, kfs, pts, host_pattern, host_gradient, marg, &sys);
  // Points out: H -= Hcr Hrr^-1 Hcr^T (the point block is diagonal).
  Eigen::MatrixXd H = sys.H;
  Eigen::VectorXd g = sys.g;
  SubtractPointOuterProducts(sys, marg, options.simd != SimdMode::kOff, &H, &g);
  if (prior) AddPhotometricPrior(*prior, kfs, &H, &g);
  // Keyframe out: leaving first, then the others in window order.
  const int dim = kKf * nk;
  std::vector<int> order = {leaving};
  for (int k = 0; k < nk; ++k) {
    if (k != leaving) order.push_back(k);
  }
  Eigen::MatrixXd Hp(dim, dim);
  Eigen::VectorXd gp(dim);
  for (int a = 0; a < nk; ++a) {
    gp.segment<kKf>(kKf * a) = g.segment<kKf>(kKf * order[a]);
    for (int b = 0; b < nk; ++b) {
      Hp.block<kKf, kKf>(kKf * a, kKf * b) = H.block<kKf, kKf>(kKf * order[a], kKf * order[b]);
    }
  }
  const SchurResult reduced = SchurComplementDense(Hp, gp, kKf, options.prior_rank_tolerance);
  // The remaining keyframes enter the prior: their linearization points are fixed now (the
  // current estimate for those that had none). The gradient moves to the linearization
  // point: b0 = b - H Local(x0, x) (zero for the new ones; FEJ keeps the Jacobians there).
  std::vector<int> blocks(order.begin() + 1, order.end());
  std::vector<Key> keys;
  for (int k : blocks) {
    PhotometricBAKeyframe& kf = kfs[k];
    if (!kf.has_lin || !options.first_estimate_jacobians) {
      kf.has_lin = true;
      kf.lin_T_w_c = kf.T_w_c;
      kf.lin_brightness = kf.brightness;
    }
    keys.push_back(PhotometricPoseKey(kf.id));
    keys.push_back(PhotometricAffineKey(kf.id));
  }
  const Values x0 = PriorValues(keys, kfs, blocks, true);
  Eigen::VectorXd delta(kKf * static_cast<int>(blocks.size()));
  for (size_t j = 0; j < blocks.size(); ++j) {
    const PhotometricBAKeyframe& kf = kfs[blocks[j]];
    delta.segment<6>(kKf * j) = kf.lin_T_w_c.Local(kf.T_w_c);
    delta[kKf * j + 6] = kf.brightness.a - kf.lin_brightness.a;
    delta[kKf * j + 7] = kf.brightness.b - kf.lin_brightness.b;
  }
  const Eigen::VectorXd b0 = reduced.b - reduced.H * delta;
  const Eigen::MatrixXd Hs = 0.5 * (reduced.H + reduced.H.transpose());
  if (!Hs.allFinite() || !b0.allFinite() || !Hp.allFinite()) {
    // Non-finite information (a diverged keyframe or point, e.g. after re-initializing on
    // noise frames): the window forgets instead of carrying NaN into every later BA (found
    // by `dvio corrupt --fault noise_frames`, which used to abort the run here). No
    // keyframe keeps a linearization point; the caller counts the reset.
    for (PhotometricBAKeyframe& kf : kfs) kf.has_lin = false;
    out.prior = nullptr;
    out.prior_rank = 0;
    out.non_finite = true;
    return out;
  }
  const double scale = std::max(1.0, Hp.cwiseAbs().maxCoeff());
  out.prior = MarginalPriorFactor::FromHessian(keys, x0, Hs, b0, options.prior_rank_tolerance, 1e-6, 1e-12 * scale);
  out.prior_rank = out.prior ? out.prior->rank() : 0;
  return out;
}

}  // namespace dvio
