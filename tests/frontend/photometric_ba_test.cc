// Windowed photometric BA (frontend/photometric_ba.h): the pair residual's Jacobian w.r.t.
// host and target keyframe (pose through the BA's retraction, brightness) and inverse depth
// by central differences, with large residuals; one LM step against a dense Gauss-Newton
// reference without the Schur complement; and convergence on noise-free rendered frames.
// Marginalization (issue 13): the prior equals the dense Schur complement of the window's
// Hessian; the 7 gauge directions stay null in prior + remaining factors with first-estimate
// Jacobians (and not without); points of the leaving host are marginalized or dropped.
#include "dvio/frontend/photometric_ba.h"

#include <gtest/gtest.h>

#include <limits>

#include <random>

#include "dvio/frontend/pixel_selector.h"
#include "dvio/solvers/schur_complement.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

// A smooth analytic image with its exact gradient (float interface of PyramidLevel).
struct AnalyticImage {
  bool Inside(float x, float y, float border) const {
    return x >= border && y >= border && x < 752 - 1 - border && y < 480 - 1 - border;
  }
  Eigen::Vector3f Interpolate(float xf, float yf) const {
    const double x = xf, y = yf;
    return Eigen::Vector3d(100 + 30 * std::sin(0.1 * x + 0.05 * y) + 20 * std::cos(0.04 * x - 0.1 * y),
                           3 * std::cos(0.1 * x + 0.05 * y) - 0.8 * std::sin(0.04 * x - 0.1 * y),
                           1.5 * std::cos(0.1 * x + 0.05 * y) + 2 * std::sin(0.04 * x - 0.1 * y))
        .cast<float>();
  }
};

// The BA's retraction of a keyframe: T <- T (Exp(dtheta), dp), a += da, b += db.
void Retract(const Eigen::Matrix<double, 8, 1>& x, SE3* T, AffineBrightness* ab) {
  *T = *T * SE3(SO3::Exp(x.head<3>()), x.segment<3>(3));
  ab->a += x[6];
  ab->b += x[7];
}

TEST(PhotometricBATest, PairJacobianMatchesCentralDifferences) {
  const PinholeCamera cam = testing::TestPinhole();
  const AnalyticImage image;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0;
  double max_residual = 0.0;
  for (int trial = 0; trial < 200 && checked < 40; ++trial) {
    const SE3 T_w_h(SO3::Exp(0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng))), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const SE3 T_w_t = T_w_h * SE3(SO3::Exp(0.05 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                                  0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const AffineBrightness ab_h{0.3 * u(rng), 20 * u(rng)}, ab_t{0.3 * u(rng), 20 * u(rng)};
    const Eigen::Vector2d pixel(376 + 250 * u(rng), 240 + 150 * u(rng));
    const double rho = 0.5 + 0.4 * u(rng);
    std::array<float, kPatternSize> host;
    for (float& v : host) v = static_cast<float>(128 + 100 * u(rng));  // large residuals
    const int k = checked % kPatternSize;
    auto residual = [&](const SE3& Th, const AffineBrightness& ah, const SE3& Tt, const AffineBrightness& at,
                        double r_idepth, double* r, Vector17* J) {
      bool found = false;
      EvaluatePhotometricBAPair(cam, Th, ah, Tt, at, image, pixel, r_idepth, host, J != nullptr,
                                [&](int kk, double rk, const Vector17& Jk) {
                                  if (kk != k) return;
                                  *r = rk;
                                  if (J) *J = Jk;
                                  found = true;
                                });
      return found;
    };
    double r0;
    Vector17 J;
    if (!residual(T_w_h, ab_h, T_w_t, ab_t, rho, &r0, &J)) continue;
    max_residual = std::max(max_residual, std::abs(r0));
    // Truncation error ~ (0.1 rad/px * f h)^2 / 6 = 4e-4 relative; the float pixel
    // coordinates of the image interface add ~1e-4 px of noise, hence the tolerance below.
    const double h = 1e-3;
    Vector17 numeric;
    bool ok = true;
    for (int d = 0; d < 17; ++d) {
      double rp = 0, rm = 0;
      for (int s : {1, -1}) {
        SE3 Th = T_w_h, Tt = T_w_t;
        AffineBrightness ah = ab_h, at = ab_t;
        double rd = rho;
        Eigen::Matrix<double, 8, 1> x = Eigen::Matrix<double, 8, 1>::Zero();
        if (d < 8) {
          x[d] = s * h;
          Retract(x, &Th, &ah);
        } else if (d < 16) {
          x[d - 8] = s * h;
          Retract(x, &Tt, &at);
        } else {
          rd += s * h;
        }
        ok = ok && residual(Th, ah, Tt, at, rd, s > 0 ? &rp : &rm, nullptr);
      }
      numeric[d] = (rp - rm) / (2 * h);
    }
    if (!ok) continue;
    const double scale = std::max(1.0, J.cwiseAbs().maxCoeff());
    for (int d = 0; d < 17; ++d) {
      EXPECT_NEAR(J[d], numeric[d], 2e-3 * std::max(std::abs(numeric[d]), 0.1 * scale))
          << "entry " << d << " case " << checked;
    }
    ++checked;
  }
  EXPECT_GE(checked, 40);
  EXPECT_GT(max_residual, 50.0);  // the check covered large residuals
}

// The keyframes of a test window: poses T on level 0 of pyramids[i], ids from 10 (ids are
// not window indices).
std::vector<PhotometricBAKeyframe> TestKeyframes(const std::vector<SE3>& T, const std::vector<ImagePyramid>& pyramids) {
  std::vector<PhotometricBAKeyframe> k;
  for (size_t i = 0; i < T.size(); ++i) {
    PhotometricBAKeyframe b;
    b.T_w_c = T[i];
    b.image = &pyramids[i].level(0);
    b.id = static_cast<int>(i) + 10;
    k.push_back(b);
  }
  return k;
}

// The pixel selector's `count` points of `pyramid` (keyframe `host`), 8 px inside the image,
// at the inverse depths of the rendered `depth`, appended to `out`.
void AppendTruePoints(const PinholeCamera& cam, const ImagePyramid& pyramid, const cv::Mat& depth, int host, int count,
                      std::vector<PhotometricBAPoint>* out) {
  for (const SelectedPixel& p : PixelSelector().Select(pyramid, count)) {
    if (p.x < 8 || p.y < 8 || p.x >= cam.width() - 8 || p.y >= cam.height() - 8) continue;
    PhotometricBAPoint b;
    b.host = host;
    b.pixel = Eigen::Vector2d(p.x, p.y);
    b.idepth = 1.0 / depth.at<float>(p.y, p.x);
    out->push_back(b);
  }
}

// Three keyframes of the rendered room; points of keyframe 0 and 1 with true inverse depths.
struct Window {
  testing::TestRoom room;
  PinholeCamera cam = testing::TestPinhole();
  std::vector<SE3> T_true;
  std::vector<ImagePyramid> pyramids;
  std::vector<PhotometricBAPoint> points_true;

  explicit Window(int points_per_host) {
    const SE3 T0(SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3));
    T_true = {T0, T0 * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.02, 0.01)), Eigen::Vector3d(0.08, 0.01, 0.03)),
              T0 * SE3(SO3::Exp(Eigen::Vector3d(-0.01, -0.04, 0.02)), Eigen::Vector3d(0.16, -0.02, 0.05)),
              T0 * SE3(SO3::Exp(Eigen::Vector3d(0.02, -0.05, 0.0)), Eigen::Vector3d(0.22, 0.03, 0.09))};
    for (int h = 0; h < static_cast<int>(T_true.size()); ++h) {
      cv::Mat depth;
      pyramids.emplace_back(room.Render(cam, T_true[h], &depth), 3);
      if (h < 2) AppendTruePoints(cam, pyramids.back(), depth, h, points_per_host, &points_true);
    }
  }
  std::vector<PhotometricBAKeyframe> Keyframes(const std::vector<SE3>& T) const { return TestKeyframes(T, pyramids); }
};

double RotDeg(const SE3& a, const SE3& b) { return (a.inverse() * b).rotation().Log().norm() * 180.0 / M_PI; }

TEST(PhotometricBATest, OneStepMatchesDenseGaussNewton) {
  // Small problem: 2 fixed keyframes, 2 free, ~60 points; quadratic cost (no Huber), no
  // priors, negligible damping: the Schur-complement LM step must equal the dense GN step
  // of the full system [keyframes, inverse depths].
  const Window w(40);
  const int np = static_cast<int>(w.points_true.size());
  ASSERT_GT(np, 40);
  std::vector<SE3> T = w.T_true;
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.001, -0.002, 0.001)), Eigen::Vector3d(0.004, -0.003, 0.002));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.002, 0.001, 0.0)), Eigen::Vector3d(-0.003, 0.002, 0.004));
  std::vector<PhotometricBAPoint> pts = w.points_true;
  for (int i = 0; i < np; ++i) pts[i].idepth *= 1.0 + 0.03 * ((i % 7) - 3) / 3.0;
  PhotometricBAOptions opt;
  opt.max_iterations = 1;
  opt.marginalize = false;  // the fixed-keyframe gauge
  opt.fixed_keyframes = 2;
  opt.huber_threshold = 1e9;
  opt.outlier_energy = 1e12;
  opt.min_target_gradient_ratio = 0.0;  // no outlier test: every in-view pair
  opt.lambda_initial = 1e-12;
  opt.pose_prior_weight = 0.0;
  opt.brightness_prior_weight = 0.0;

  // Dense reference: stack all residuals of in-view pairs.
  const std::vector<PhotometricBAKeyframe> k0 = w.Keyframes(T);
  const int dim = 16 + np;
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> res;
  for (int i = 0; i < np; ++i) {
    std::array<float, kPatternSize> hp;
    for (int k = 0; k < kPatternSize; ++k) {
      hp[k] = k0[pts[i].host].image->InterpolateIntensity(static_cast<float>(pts[i].pixel.x() + kResidualPattern[k][0]),
                                                          static_cast<float>(pts[i].pixel.y() + kResidualPattern[k][1]));
    }
    for (int t = 0; t < 4; ++t) {
      if (t == pts[i].host) continue;
      EvaluatePhotometricBAPair(w.cam, k0[pts[i].host].T_w_c, {}, k0[t].T_w_c, {}, *k0[t].image, pts[i].pixel,
                                pts[i].idepth, hp, true, [&](int, double r, const Vector17& J) {
                                  Eigen::VectorXd row = Eigen::VectorXd::Zero(dim);
                                  const int blocks[2] = {pts[i].host - 2, t - 2};
                                  for (int a = 0; a < 2; ++a) {
                                    if (blocks[a] >= 0) row.segment<8>(8 * blocks[a]) += J.segment<8>(8 * a);
                                  }
                                  row[16 + i] = J[16];
                                  rows.push_back(row);
                                  res.push_back(r);
                                });
    }
  }
  Eigen::MatrixXd A(rows.size(), dim);
  Eigen::VectorXd b(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    A.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
    b[static_cast<Eigen::Index>(r)] = res[r];
  }
  const Eigen::VectorXd dense = -(A.transpose() * A).ldlt().solve(A.transpose() * b);

  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(T);
  std::vector<PhotometricBAPoint> out = pts;
  const PhotometricBASummary s = RunPhotometricBA(w.cam, opt, &kfs, &out);
  ASSERT_EQ(s.accepted, 1);
  for (int f = 2; f < 4; ++f) {
    SE3 Tf = T[f];
    AffineBrightness ab;
    Retract(dense.segment<8>(8 * (f - 2)), &Tf, &ab);
    EXPECT_LT((Tf.translation() - kfs[f].T_w_c.translation()).norm(), 1e-7) << "keyframe " << f;
    EXPECT_LT(RotDeg(Tf, kfs[f].T_w_c), 1e-5) << "keyframe " << f;
    EXPECT_NEAR(kfs[f].brightness.a, ab.a, 1e-7);
    EXPECT_NEAR(kfs[f].brightness.b, ab.b, 1e-5);
  }
  for (int i = 0; i < np; ++i) EXPECT_NEAR(out[i].idepth, pts[i].idepth + dense[16 + i], 1e-7) << "point " << i;
}

TEST(PhotometricBATest, ConvergesToTruthOnRenderedFrames) {
  const Window w(600);
  std::vector<SE3> T = w.T_true;
  // Tracking-sized errors: 5-8 mm / 0.2-0.3 deg off on the free keyframes, inverse depths
  // up to 5% off (a few pixels of reprojection error at level 0).
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.003, -0.004, 0.002)), Eigen::Vector3d(0.005, -0.003, 0.004));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.004, 0.002, 0.001)), Eigen::Vector3d(-0.004, 0.006, -0.003));
  std::vector<PhotometricBAPoint> pts = w.points_true;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (PhotometricBAPoint& p : pts) p.idepth *= 1.0 + 0.05 * u(rng);
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(T);
  PhotometricBAOptions opt;
  opt.marginalize = false;  // the fixed-keyframe gauge
  opt.fixed_keyframes = 2;
  opt.max_iterations = 30;
  opt.min_relative_decrease = 0.0;
  // Reference: the same BA started at the truth. The model has a small bias of its own
  // (level 0 only, the pattern is not warped, point-sampled textures), ~1 mm here.
  std::vector<PhotometricBAPoint> pts_ref = w.points_true;
  std::vector<PhotometricBAKeyframe> kfs_ref = w.Keyframes(w.T_true);
  const PhotometricBASummary ref = RunPhotometricBA(w.cam, opt, &kfs_ref, &pts_ref);
  const PhotometricBASummary s = RunPhotometricBA(w.cam, opt, &kfs, &pts);
  EXPECT_GT(s.accepted, 2);
  EXPECT_LT(s.final_energy, 0.5 * s.initial_energy);
  EXPECT_LT(s.final_energy, 1.05 * ref.final_energy);
  EXPECT_LT(s.num_outlier_pairs, 0.05 * s.num_pairs);
  for (int f = 2; f < 4; ++f) {
    EXPECT_LT((kfs[f].T_w_c.translation() - w.T_true[f].translation()).norm(), 2e-3) << "keyframe " << f;
    EXPECT_LT(RotDeg(kfs[f].T_w_c, w.T_true[f]), 0.05) << "keyframe " << f;
  }
  std::vector<double> rel;
  for (size_t i = 0; i < pts.size(); ++i) rel.push_back(std::abs(pts[i].idepth / w.points_true[i].idepth - 1.0));
  std::sort(rel.begin(), rel.end());
  EXPECT_LT(rel[rel.size() / 2], 0.01);  // median inverse-depth error under 1%
  EXPECT_LT(rel[rel.size() * 9 / 10], 0.05);
}

// ba.simd = auto (intensity-only candidate energies, pattern pixels as lanes) with
// ba.fused_candidates (candidates evaluated by a linearization, kept when accepted) and
// ba.tiled_schur against simd off without fusion or tiles (the original loop over
// EvaluatePhotometricBAPattern, an energy pass per candidate, a linearization after each
// acceptance, Eigen's rank update per point): the same bits in every output, with
// the marginalization gauge (free after a prior) and with fixed keyframes.
TEST(PhotometricBATest, BatchedCandidateEnergyGivesTheOriginalBits) {
  const Window w(600);
  std::vector<SE3> T = w.T_true;
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.003, -0.004, 0.002)), Eigen::Vector3d(0.005, -0.003, 0.004));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.004, 0.002, 0.001)), Eigen::Vector3d(-0.004, 0.006, -0.003));
  std::vector<PhotometricBAPoint> start = w.points_true;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (PhotometricBAPoint& p : start) p.idepth *= 1.0 + 0.05 * u(rng);
  // The prefetch (ba.prefetch) changes no value either: each side with and without it.
  for (int c = 0; c < 4; ++c) {
    const bool marginalize = c < 2, prefetch = c % 2 == 0;
    PhotometricBAOptions on, off;
    on.marginalize = off.marginalize = marginalize;
    off.simd = SimdMode::kOff;
    off.fused_candidates = false;
    off.tiled_schur = false;
    on.prefetch = prefetch;
    off.prefetch = !prefetch;
    std::vector<PhotometricBAKeyframe> ka = w.Keyframes(T), kb = w.Keyframes(T);
    std::vector<PhotometricBAPoint> pa = start, pb = start;
    const PhotometricBASummary a = RunPhotometricBA(w.cam, off, &ka, &pa);
    const PhotometricBASummary b = RunPhotometricBA(w.cam, on, &kb, &pb);
    EXPECT_GT(a.accepted, 0);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.accepted, b.accepted);
    EXPECT_EQ(a.final_energy, b.final_energy);
    EXPECT_EQ(a.num_pairs, b.num_pairs);
    for (size_t k = 0; k < ka.size(); ++k) {
      EXPECT_EQ(ka[k].T_w_c.translation(), kb[k].T_w_c.translation()) << "keyframe " << k;
      EXPECT_EQ(ka[k].brightness.b, kb[k].brightness.b) << "keyframe " << k;
    }
    for (size_t i = 0; i < pa.size(); ++i) {
      ASSERT_EQ(pa[i].idepth, pb[i].idepth) << "point " << i;
      ASSERT_EQ(pa[i].hessian, pb[i].hessian) << "point " << i;
      ASSERT_EQ(pa[i].energy, pb[i].energy) << "point " << i;
      ASSERT_EQ(pa[i].num_pairs, pb[i].num_pairs) << "point " << i;
    }
  }
}

// ba.schur_chunk_points (the Schur point updates over chunks of points) and the AVX2 tile
// kernel of ba.simd auto against the scalar tiles over all points at once (the earlier loop
// order) and against Eigen's per-point rank update: the same bits in every output, with the
// marginalization gauge and with fixed keyframes. Chunks of 7 and 64 points (the default)
// split the ~600 points unevenly; a window of 4 keyframes gives a 16 or 24 row triangle
// (the AVX2 kernel's 8-row tiles and its 4-row remainder). ba.sparse_schur (zero keyframe
// blocks of Hcr skipped) on and off.
TEST(PhotometricBATest, ChunkedAvx2SchurUpdatesGiveTheOriginalBits) {
  const Window w(600);
  std::vector<SE3> T = w.T_true;
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.003, -0.004, 0.002)), Eigen::Vector3d(0.005, -0.003, 0.004));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.004, 0.002, 0.001)), Eigen::Vector3d(-0.004, 0.006, -0.003));
  std::vector<PhotometricBAPoint> start = w.points_true;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (PhotometricBAPoint& p : start) p.idepth *= 1.0 + 0.05 * u(rng);
  // Some points leave some targets' view: their Hcr columns have zero keyframe blocks, which
  // ba.sparse_schur skips.
  for (size_t i = 0; i < start.size(); i += 7) start[i].idepth *= 6.0;
  {
    PhotometricBAOptions o;
    o.marginalize = false;
    const PhotometricWindowSystem sys = LinearizePhotometricWindow(w.cam, o, w.Keyframes(T), start);
    int zero_blocks = 0;
    for (Eigen::Index i = 0; i < sys.Hcr.cols(); ++i) {
      bool used = false;
      for (int b = 0; b < sys.Hcr.rows() / 8; ++b) used = used || !sys.Hcr.col(i).segment<8>(8 * b).isZero(0.0);
      if (!used) continue;
      for (int b = 0; b < sys.Hcr.rows() / 8; ++b) zero_blocks += sys.Hcr.col(i).segment<8>(8 * b).isZero(0.0);
    }
    EXPECT_GT(zero_blocks, 30);
  }
  struct Variant {
    bool tiled;
    SimdMode simd;
    int chunk;
    bool sparse;
  };
  const Variant variants[] = {{false, SimdMode::kAuto, 64, true}, {true, SimdMode::kOff, 64, true},
                              {true, SimdMode::kAuto, 7, true},   {true, SimdMode::kAuto, 64, true},
                              {true, SimdMode::kAuto, 64, false}, {true, SimdMode::kAuto, 100000, true}};
  for (int c = 0; c < 2; ++c) {
    PhotometricBAOptions ref_opt;
    ref_opt.marginalize = c == 0;
    ref_opt.simd = SimdMode::kOff;
    ref_opt.schur_chunk_points = 0;  // the scalar tiles, all points in one pass
    std::vector<PhotometricBAKeyframe> ka = w.Keyframes(T);
    std::vector<PhotometricBAPoint> pa = start;
    const PhotometricBASummary a = RunPhotometricBA(w.cam, ref_opt, &ka, &pa);
    EXPECT_GT(a.accepted, 0);
    for (const Variant& v : variants) {
      PhotometricBAOptions opt = ref_opt;
      opt.tiled_schur = v.tiled;
      opt.simd = v.simd;
      opt.schur_chunk_points = v.chunk;
      opt.sparse_schur = v.sparse;
      std::vector<PhotometricBAKeyframe> kb = w.Keyframes(T);
      std::vector<PhotometricBAPoint> pb = start;
      const PhotometricBASummary b = RunPhotometricBA(w.cam, opt, &kb, &pb);
      SCOPED_TRACE("marginalize " + std::to_string(ref_opt.marginalize) + " tiled " + std::to_string(v.tiled) +
                   " simd " + std::to_string(static_cast<int>(v.simd)) + " chunk " + std::to_string(v.chunk) +
                   " sparse " + std::to_string(v.sparse));
      EXPECT_EQ(a.iterations, b.iterations);
      EXPECT_EQ(a.accepted, b.accepted);
      EXPECT_EQ(a.final_energy, b.final_energy);
      for (size_t k = 0; k < ka.size(); ++k) {
        EXPECT_EQ(ka[k].T_w_c.translation(), kb[k].T_w_c.translation()) << "keyframe " << k;
        EXPECT_EQ(ka[k].T_w_c.rotation().quaternion().coeffs(), kb[k].T_w_c.rotation().quaternion().coeffs());
        EXPECT_EQ(ka[k].brightness.a, kb[k].brightness.a) << "keyframe " << k;
      }
      for (size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].idepth, pb[i].idepth) << "point " << i;
    }
  }
}

// Host intensities of a point's pattern (as the BA samples them).
std::array<float, kPatternSize> HostPatternOf(const PhotometricBAKeyframe& host, const PhotometricBAPoint& p) {
  std::array<float, kPatternSize> hp;
  for (int k = 0; k < kPatternSize; ++k) {
    hp[k] = host.image->InterpolateIntensity(static_cast<float>(p.pixel.x() + kResidualPattern[k][0]),
                                             static_cast<float>(p.pixel.y() + kResidualPattern[k][1]));
  }
  return hp;
}

// Dense normal equations of the points `which` over [keyframes (8 each), those points], from
// the reference Jacobian (PhotometricBAJacobian) at the current estimate, no robust weights.
void DenseWindowSystem(const PinholeCamera& cam, const std::vector<PhotometricBAKeyframe>& kfs,
                       const std::vector<PhotometricBAPoint>& pts, const std::vector<int>& which, Eigen::MatrixXd* H,
                       Eigen::VectorXd* b) {
  const int nk = static_cast<int>(kfs.size()), dim = 8 * nk + static_cast<int>(which.size());
  H->setZero(dim, dim);
  b->setZero(dim);
  for (size_t j = 0; j < which.size(); ++j) {
    const PhotometricBAPoint& p = pts[which[j]];
    const std::array<float, kPatternSize> hp = HostPatternOf(kfs[p.host], p);
    for (int t = 0; t < nk; ++t) {
      if (t == p.host) continue;
      EvaluatePhotometricBAPair(cam, kfs[p.host].T_w_c, kfs[p.host].brightness, kfs[t].T_w_c, kfs[t].brightness,
                                *kfs[t].image, p.pixel, p.idepth, hp, true, [&](int, double r, const Vector17& J) {
                                  Eigen::VectorXd row = Eigen::VectorXd::Zero(dim);
                                  row.segment<8>(8 * p.host) += J.segment<8>(0);
                                  row.segment<8>(8 * t) += J.segment<8>(8);
                                  row[8 * nk + static_cast<int>(j)] = J[16];
                                  *H += row * row.transpose();
                                  *b += row * r;
                                });
    }
  }
}

PhotometricBAOptions QuadraticOptions() {
  PhotometricBAOptions opt;
  opt.huber_threshold = 1e9;  // no robust weights, no outliers: a plain quadratic
  opt.outlier_energy = 1e12;
  opt.min_target_gradient_ratio = 0.0;  // no outlier test: every in-view pair
  opt.marginalize_out_of_view = false;
  return opt;
}

// Removes keyframe `leaving` and every point not kept from (kfs, pts), re-indexing hosts.
void ApplyMarginalization(const PhotometricMarginalization& m, int leaving, std::vector<PhotometricBAKeyframe>* kfs,
                          std::vector<PhotometricBAPoint>* pts) {
  std::vector<PhotometricBAPoint> keep;
  for (size_t i = 0; i < pts->size(); ++i) {
    if (m.fate[i] != PointFate::kKept) continue;
    PhotometricBAPoint p = (*pts)[i];
    ASSERT_NE(p.host, leaving) << "a point of the leaving keyframe was kept";
    if (p.host > leaving) --p.host;
    keep.push_back(p);
  }
  *pts = keep;
  kfs->erase(kfs->begin() + leaving);
}

TEST(PhotometricBATest, MarginalPriorEqualsDenseSchurComplementOfTheWindow) {
  const Window w(60);
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(w.T_true);
  for (size_t k = 0; k < kfs.size(); ++k) kfs[k].brightness = {0.04 * k - 0.05, 3.0 * k - 2.0};
  std::vector<PhotometricBAPoint> pts = w.points_true;
  for (size_t i = 0; i < pts.size(); ++i) pts[i].idepth *= 1.0 + 0.02 * ((i % 5) - 2.0) / 2.0;  // nonzero gradient
  const PhotometricBAOptions opt = QuadraticOptions();
  const std::vector<PhotometricBAKeyframe> before = kfs;
  // Stage 1: keyframe 0 and its points leave, no prior yet.
  const PhotometricMarginalization m1 = MarginalizePhotometricKeyframe(w.cam, opt, 0, &kfs, pts, {}, nullptr);
  ASSERT_TRUE(m1.prior);
  ASSERT_GT(m1.num_marginalized, 40);
  std::vector<int> which;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (m1.fate[i] == PointFate::kMarginalized) which.push_back(static_cast<int>(i));
  }
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  DenseWindowSystem(w.cam, before, pts, which, &H, &b);
  std::vector<int> eliminate;
  for (int d = 0; d < 8; ++d) eliminate.push_back(d);
  for (size_t j = 0; j < which.size(); ++j) eliminate.push_back(32 + static_cast<int>(j));
  Eigen::MatrixXd Hr;
  Eigen::VectorXd br;
  SchurComplement(H, b, eliminate, &Hr, &br);
  const double h_scale = Hr.cwiseAbs().maxCoeff(), b_scale = br.cwiseAbs().maxCoeff();
  EXPECT_LT((m1.prior->CachedHessian() - Hr).cwiseAbs().maxCoeff(), 1e-9 * h_scale);
  EXPECT_LT((m1.prior->Gradient() - br).cwiseAbs().maxCoeff(), 1e-9 * b_scale);
  ASSERT_EQ(m1.prior->keys().size(), 6u);
  EXPECT_EQ(m1.prior->keys()[0], PhotometricPoseKey(11));
  EXPECT_EQ(m1.prior->keys()[1], PhotometricAffineKey(11));
  for (size_t k = 1; k < kfs.size(); ++k) EXPECT_TRUE(kfs[k].has_lin) << "keyframe " << k << " entered the prior";

  // Stage 2: keyframe 1 (now index 0) leaves with the stage-1 prior folded in (estimates
  // unchanged, so the first-estimate Jacobians are the current ones).
  std::vector<PhotometricBAKeyframe> kfs2 = kfs;
  std::vector<PhotometricBAPoint> pts2 = pts;
  ApplyMarginalization(m1, 0, &kfs2, &pts2);
  const std::vector<PhotometricBAKeyframe> before2 = kfs2;
  const PhotometricMarginalization m2 =
      MarginalizePhotometricKeyframe(w.cam, opt, 0, &kfs2, pts2, {}, m1.prior.get());
  ASSERT_TRUE(m2.prior);
  which.clear();
  for (size_t i = 0; i < pts2.size(); ++i) {
    if (m2.fate[i] == PointFate::kMarginalized) which.push_back(static_cast<int>(i));
  }
  ASSERT_GT(which.size(), 40u);
  DenseWindowSystem(w.cam, before2, pts2, which, &H, &b);
  H.topLeftCorner(24, 24) += m1.prior->CachedHessian();
  b.head(24) += m1.prior->Gradient();
  eliminate.clear();
  for (int d = 0; d < 8; ++d) eliminate.push_back(d);
  for (size_t j = 0; j < which.size(); ++j) eliminate.push_back(24 + static_cast<int>(j));
  SchurComplement(H, b, eliminate, &Hr, &br);
  EXPECT_LT((m2.prior->CachedHessian() - Hr).cwiseAbs().maxCoeff(), 1e-9 * Hr.cwiseAbs().maxCoeff());
  EXPECT_LT((m2.prior->Gradient() - br).cwiseAbs().maxCoeff(), 1e-9 * br.cwiseAbs().maxCoeff());
}

// Largest |H n| / (|H| |n|) over the 7 gauge directions n of the window (keyframes at their
// linearization points, points at their current inverse depths), H = the remaining factors'
// full Hessian [keyframes, points] plus the prior.
double GaugeLeak(const PinholeCamera& cam, const PhotometricBAOptions& opt,
                 const std::vector<PhotometricBAKeyframe>& kfs,
                 const std::vector<PhotometricBAPoint>& pts, const MarginalPriorFactor& prior, double* prior_leak) {
  const PhotometricWindowSystem sys = LinearizePhotometricWindow(cam, opt, kfs, pts);
  const int nk = static_cast<int>(kfs.size()), np = static_cast<int>(pts.size()), dk = 8 * nk;
  Eigen::MatrixXd Hk = sys.H;
  Eigen::VectorXd gk = sys.g;
  Eigen::MatrixXd Hp = Eigen::MatrixXd::Zero(dk, dk);
  Eigen::VectorXd gp = Eigen::VectorXd::Zero(dk);
  AddPhotometricPrior(prior, kfs, &Hp, &gp);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dk + np, dk + np);
  H.topLeftCorner(dk, dk) = Hk + Hp;
  H.topRightCorner(dk, np) = sys.Hcr;
  H.bottomLeftCorner(np, dk) = sys.Hcr.transpose();
  for (int i = 0; i < np; ++i) H(dk + i, dk + i) = sys.Hrr[i];
  const Eigen::MatrixXd N = PhotometricGaugeDirections(kfs, &pts, opt.first_estimate_jacobians);
  double leak = 0.0;
  *prior_leak = 0.0;
  for (int j = 0; j < 7; ++j) {
    leak = std::max(leak, (H * N.col(j)).norm() / (H.norm() * N.col(j).norm()));
    const Eigen::VectorXd nk_j = N.col(j).head(dk);
    *prior_leak = std::max(*prior_leak, (Hp * nk_j).norm() / (Hp.norm() * nk_j.norm()));
  }
  return leak;
}

// The marginalization's point updates (H -= u u^T / H_rr) with simd auto (AVX2, the zero
// keyframe blocks skipped) against simd off (Eigen's expression per point): the same prior
// bits over two marginalizations (the second with the first's prior folded in and a BA in
// between, so first-estimate Jacobians and nonzero gradients), default robust options.
TEST(PhotometricBATest, MarginalizationPointUpdatesGiveTheOriginalBits) {
  const Window w(300);
  std::vector<SE3> T = w.T_true;
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.004, 0.002, 0.001)), Eigen::Vector3d(-0.004, 0.006, -0.003));
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(T);
  for (size_t k = 0; k < kfs.size(); ++k) kfs[k].brightness = {0.04 * k - 0.05, 3.0 * k - 2.0};
  std::vector<PhotometricBAPoint> pts = w.points_true;
  for (size_t i = 0; i < pts.size(); ++i) pts[i].idepth *= 1.0 + 0.02 * ((i % 5) - 2.0) / 2.0;
  PhotometricBAOptions on, off;
  off.simd = SimdMode::kOff;
  std::vector<PhotometricBAKeyframe> ka = kfs, kb = kfs;
  const PhotometricMarginalization a1 = MarginalizePhotometricKeyframe(w.cam, off, 0, &ka, pts, {}, nullptr);
  const PhotometricMarginalization b1 = MarginalizePhotometricKeyframe(w.cam, on, 0, &kb, pts, {}, nullptr);
  ASSERT_TRUE(a1.prior && b1.prior);
  ASSERT_GT(a1.num_marginalized, 40);
  EXPECT_EQ(a1.num_marginalized, b1.num_marginalized);
  EXPECT_EQ(a1.fate, b1.fate);
  ASSERT_EQ(a1.prior->CachedHessian().size(), b1.prior->CachedHessian().size());
  EXPECT_EQ(a1.prior->CachedHessian(), b1.prior->CachedHessian());
  EXPECT_EQ(a1.prior->Gradient(), b1.prior->Gradient());
  std::vector<PhotometricBAPoint> pa = pts, pb = pts;
  ApplyMarginalization(a1, 0, &ka, &pa);
  ApplyMarginalization(b1, 0, &kb, &pb);
  RunPhotometricBA(w.cam, off, &ka, &pa, a1.prior.get());
  RunPhotometricBA(w.cam, on, &kb, &pb, b1.prior.get());
  const PhotometricMarginalization a2 = MarginalizePhotometricKeyframe(w.cam, off, 0, &ka, pa, {}, a1.prior.get());
  const PhotometricMarginalization b2 = MarginalizePhotometricKeyframe(w.cam, on, 0, &kb, pb, {}, b1.prior.get());
  ASSERT_TRUE(a2.prior && b2.prior);
  ASSERT_GT(a2.num_marginalized, 10);
  EXPECT_EQ(a2.fate, b2.fate);
  EXPECT_EQ(a2.prior->CachedHessian(), b2.prior->CachedHessian());
  EXPECT_EQ(a2.prior->Gradient(), b2.prior->Gradient());
  EXPECT_EQ(a2.prior->r0(), b2.prior->r0());
}

// The bitwise tests' window (BatchedProjection..., PairKernel...): w's four keyframes plus
// nk - 4 perturbed copies, brightness per keyframe, linearization points on two of every
// three keyframes (FEJ pairs; lin_a_offset added to their a there), inverse depths
// perturbed, some points behind targets or leaving their view. Draws from rng in one order.
void BitwiseWindow(const Window& w, int nk, double lin_a_offset, std::mt19937* rng_io,
                   std::vector<PhotometricBAKeyframe>* kfs_out, std::vector<PhotometricBAPoint>* pts_out) {
  std::mt19937& rng = *rng_io;
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<SE3> T = w.T_true;
  while (static_cast<int>(T.size()) < nk) {
    T.push_back(w.T_true[T.size() % 4] * SE3(SO3::Exp(0.01 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                                             0.02 * Eigen::Vector3d(u(rng), u(rng), u(rng))));
  }
  std::vector<PhotometricBAKeyframe>& kfs = *kfs_out;
  kfs = w.Keyframes({T.begin(), T.begin() + 4});
  for (int k = 4; k < nk; ++k) {
    PhotometricBAKeyframe b = kfs[k % 4];
    b.T_w_c = T[k];
    b.id = 10 + k;
    kfs.push_back(b);
  }
  for (size_t k = 0; k < kfs.size(); ++k) {
    kfs[k].brightness = {0.03 * k - 0.05, 2.0 * k - 3.0};
    if (k % 3 == 0) continue;
    kfs[k].has_lin = true;
    kfs[k].lin_T_w_c = kfs[k].T_w_c * SE3(SO3::Exp(0.003 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                                          0.005 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    kfs[k].lin_brightness = kfs[k].brightness;
    kfs[k].lin_brightness.a += lin_a_offset;
  }
  std::vector<PhotometricBAPoint>& pts = *pts_out;
  pts = w.points_true;
  for (size_t i = 0; i < pts.size(); ++i) {
    pts[i].idepth *= 1.0 + 0.03 * u(rng);
    if (i % 97 == 5) pts[i].idepth = -40.0;  // behind some targets
    if (i % 89 == 7) pts[i].idepth *= 8.0;    // leaves some targets' view
  }
}

// ba.batched_projection (Linearize's projections four targets per AVX2 step, at the current
// estimate and at the first-estimate linearization points) against one ProjectReferencePoint
// call per pair: the same bits in the whole linearized system and in a BA run. Windows of 4
// keyframes (one lane group), 7 (two, three padding lanes) and 10 (the pose table on the
// heap), with linearization points on some keyframes (FEJ pairs), points out of view and
// behind the camera.
TEST(PhotometricBATest, BatchedProjectionGivesTheOriginalBits) {
  const Window w(300);
  std::mt19937 rng(21);
  for (const int nk : {4, 7, 10}) {
    std::vector<PhotometricBAKeyframe> kfs;
    std::vector<PhotometricBAPoint> pts;
    BitwiseWindow(w, nk, 0.0, &rng, &kfs, &pts);
    PhotometricBAOptions on, off;
    off.batched_projection = false;
    const PhotometricWindowSystem a = LinearizePhotometricWindow(w.cam, off, kfs, pts);
    const PhotometricWindowSystem b = LinearizePhotometricWindow(w.cam, on, kfs, pts);
    int in_view = 0, out_of_view = 0;
    for (uint8_t s : a.pair) (s == 0 ? out_of_view : in_view) += 1;
    EXPECT_GT(in_view, 1000) << nk;
    EXPECT_GT(out_of_view, static_cast<int>(pts.size())) << nk;  // the host pairs and more
    ASSERT_EQ(a.H.rows(), 8 * nk);
    EXPECT_EQ(a.pair, b.pair) << nk;
    EXPECT_TRUE(a.H == b.H) << nk;
    EXPECT_TRUE(a.g == b.g) << nk;
    EXPECT_TRUE(a.Hcr == b.Hcr) << nk;
    EXPECT_EQ(a.Hrr, b.Hrr) << nk;
    EXPECT_EQ(a.gr, b.gr) << nk;
    EXPECT_EQ(a.point_energy, b.point_energy) << nk;
    EXPECT_EQ(a.energy, b.energy) << nk;
    // FEJ mattered: Jacobians at the current estimate give another system.
    PhotometricBAOptions no_fej = off;
    no_fej.first_estimate_jacobians = false;
    EXPECT_FALSE(LinearizePhotometricWindow(w.cam, no_fej, kfs, pts).H == a.H) << nk;
    std::vector<PhotometricBAKeyframe> ka = kfs, kb = kfs;
    std::vector<PhotometricBAPoint> pa = pts, pb = pts;
    const PhotometricBASummary sa = RunPhotometricBA(w.cam, off, &ka, &pa);
    const PhotometricBASummary sb = RunPhotometricBA(w.cam, on, &kb, &pb);
    EXPECT_GT(sa.accepted, 0) << nk;
    EXPECT_EQ(sa.iterations, sb.iterations) << nk;
    EXPECT_EQ(sa.final_energy, sb.final_energy) << nk;
    for (size_t k = 0; k < ka.size(); ++k) {
      EXPECT_EQ(ka[k].T_w_c.translation(), kb[k].T_w_c.translation()) << nk << " keyframe " << k;
      EXPECT_EQ(ka[k].T_w_c.rotation().quaternion().coeffs(), kb[k].T_w_c.rotation().quaternion().coeffs());
    }
    for (size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].idepth, pb[i].idepth) << nk << " point " << i;
  }
}

// ba.pair_kernel (Linearize's per-pair products and block sums as AVX2 lanes) against the
// Eigen expressions: the same bits in the whole linearized system (windows of 4, 7 and 10
// keyframes (10: the Adj table on the heap), first-estimate pairs, points out of view and behind the camera; with and without
// the batched projections), in a BA run, and in a marginalization followed by a BA with its
// prior (every keyframe free: Hcr's buffers taken instead of copied).
TEST(PhotometricBATest, PairKernelGivesTheOriginalBits) {
  const Window w(300);
  std::mt19937 rng(23);
  for (const int nk : {4, 7, 10}) {
    std::vector<PhotometricBAKeyframe> kfs;
    std::vector<PhotometricBAPoint> pts;
    // ea at the linearization point differs from the current one
    BitwiseWindow(w, nk, 0.01, &rng, &kfs, &pts);
    for (const bool batched : {true, false}) {
      SCOPED_TRACE("nk " + std::to_string(nk) + " batched " + std::to_string(batched));
      PhotometricBAOptions on, off;
      on.batched_projection = off.batched_projection = batched;
      on.pair_kernel = true;
      off.pair_kernel = false;
      const PhotometricWindowSystem a = LinearizePhotometricWindow(w.cam, off, kfs, pts);
      const PhotometricWindowSystem b = LinearizePhotometricWindow(w.cam, on, kfs, pts);
      int used = 0;
      for (uint8_t s : a.pair) used += s == 1;
      EXPECT_GT(used, 1000);
      EXPECT_EQ(a.pair, b.pair);
      EXPECT_TRUE(a.H == b.H);
      EXPECT_TRUE(a.g == b.g);
      EXPECT_TRUE(a.Hcr == b.Hcr);
      EXPECT_EQ(a.Hrr, b.Hrr);
      EXPECT_EQ(a.gr, b.gr);
      EXPECT_EQ(a.energy, b.energy);
      std::vector<PhotometricBAKeyframe> ka = kfs, kb = kfs;
      std::vector<PhotometricBAPoint> pa = pts, pb = pts;
      const PhotometricBASummary sa = RunPhotometricBA(w.cam, off, &ka, &pa);
      const PhotometricBASummary sb = RunPhotometricBA(w.cam, on, &kb, &pb);
      EXPECT_GT(sa.accepted, 0);
      EXPECT_EQ(sa.iterations, sb.iterations);
      EXPECT_EQ(sa.final_energy, sb.final_energy);
      for (size_t k = 0; k < ka.size(); ++k) {
        EXPECT_EQ(ka[k].T_w_c.translation(), kb[k].T_w_c.translation()) << "keyframe " << k;
        EXPECT_EQ(ka[k].T_w_c.rotation().quaternion().coeffs(), kb[k].T_w_c.rotation().quaternion().coeffs());
      }
      for (size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].idepth, pb[i].idepth) << "point " << i;
      // Marginalize the oldest keyframe, then the BA of the rest with the prior (no fixed
      // keyframe).
      const PhotometricMarginalization ma = MarginalizePhotometricKeyframe(w.cam, off, 0, &ka, pa, {}, nullptr);
      const PhotometricMarginalization mb = MarginalizePhotometricKeyframe(w.cam, on, 0, &kb, pb, {}, nullptr);
      ASSERT_TRUE(ma.prior && mb.prior);
      EXPECT_EQ(ma.fate, mb.fate);
      EXPECT_EQ(ma.prior->CachedHessian(), mb.prior->CachedHessian());
      EXPECT_EQ(ma.prior->Gradient(), mb.prior->Gradient());
      ApplyMarginalization(ma, 0, &ka, &pa);
      ApplyMarginalization(mb, 0, &kb, &pb);
      const PhotometricBASummary ra = RunPhotometricBA(w.cam, off, &ka, &pa, ma.prior.get());
      const PhotometricBASummary rb = RunPhotometricBA(w.cam, on, &kb, &pb, mb.prior.get());
      EXPECT_GT(ra.accepted, 0);
      EXPECT_EQ(ra.iterations, rb.iterations);
      EXPECT_EQ(ra.final_energy, rb.final_energy);
      for (size_t k = 0; k < ka.size(); ++k) {
        EXPECT_EQ(ka[k].T_w_c.translation(), kb[k].T_w_c.translation()) << "keyframe " << k;
        EXPECT_EQ(ka[k].brightness.a, kb[k].brightness.a) << "keyframe " << k;
      }
      for (size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].idepth, pb[i].idepth) << "point " << i;
    }
  }
}

TEST(PhotometricBATest, GaugeDirectionsStayNullInPriorPlusFactorsWithFirstEstimateJacobians) {
  const Window w(60);
  std::vector<double> leaks;
  for (const bool fej : {true, false}) {
    PhotometricBAOptions opt = QuadraticOptions();
    opt.first_estimate_jacobians = fej;
    std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(w.T_true);
    std::vector<PhotometricBAPoint> pts = w.points_true;
    const PhotometricMarginalization m = MarginalizePhotometricKeyframe(w.cam, opt, 0, &kfs, pts, {}, nullptr);
    ASSERT_TRUE(m.prior);
    ApplyMarginalization(m, 0, &kfs, &pts);
    ASSERT_GT(pts.size(), 40u);
    // The estimates move on after the marginalization (as the next BA moves them).
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-1, 1);
    for (PhotometricBAKeyframe& k : kfs) {
      k.T_w_c = k.T_w_c * SE3(SO3::Exp(0.01 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                              0.02 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
      k.brightness.a += 0.02 * u(rng);
      k.brightness.b += 1.0 * u(rng);
    }
    for (PhotometricBAPoint& p : pts) p.idepth *= 1.0 + 0.05 * u(rng);
    double prior_leak = 0.0;
    const double leak = GaugeLeak(w.cam, opt, kfs, pts, *m.prior, &prior_leak);
    std::printf("FEJ %s: gauge leak %.3g (prior alone %.3g)\n", fej ? "on" : "off", leak, prior_leak);
    if (fej) {
      EXPECT_LT(prior_leak, 1e-9);
      EXPECT_LT(leak, 1e-9);
    }
    leaks.push_back(leak);
  }
  // Jacobians at the current estimate while the prior keeps its own point: the directions
  // are not null any more (the check can fail).
  EXPECT_GT(leaks[1], 1e3 * leaks[0]);
}

// A diverged keyframe (non-finite affine parameters) must not abort the run or carry NaN
// into the window: the prior is dropped and no keyframe keeps a linearization point.
TEST(PhotometricBATest, NonFiniteInformationDropsThePriorInsteadOfThrowing) {
  const Window w(60);
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(w.T_true);
  kfs[2].brightness.a = std::numeric_limits<double>::quiet_NaN();
  const std::vector<uint8_t> out_of_view(w.points_true.size(), 0);
  PhotometricMarginalization m;
  ASSERT_NO_THROW(m = MarginalizePhotometricKeyframe(w.cam, PhotometricBAOptions{}, 0, &kfs, w.points_true,
                                                     out_of_view, nullptr));
  EXPECT_TRUE(m.non_finite);
  EXPECT_EQ(m.prior, nullptr);
  for (const PhotometricBAKeyframe& kf : kfs) EXPECT_FALSE(kf.has_lin);
  // The same window without the NaN gives a prior.
  std::vector<PhotometricBAKeyframe> good = w.Keyframes(w.T_true);
  const PhotometricMarginalization ok =
      MarginalizePhotometricKeyframe(w.cam, PhotometricBAOptions{}, 0, &good, w.points_true, out_of_view, nullptr);
  EXPECT_FALSE(ok.non_finite);
  EXPECT_NE(ok.prior, nullptr);
}

TEST(PhotometricBATest, PointsOfTheLeavingHostAreMarginalizedOrDroppedNeverKept) {
  const Window w(60);
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(w.T_true);
  std::vector<PhotometricBAPoint> pts = w.points_true;
  // Unusable points of host 0: projecting out of every target (very near).
  std::vector<size_t> bad;
  for (size_t i = 0; i < pts.size() && bad.size() < 5; ++i) {
    if (pts[i].host == 0 && i % 7 == 0) {
      pts[i].idepth = 50.0;
      bad.push_back(i);
    }
  }
  ASSERT_EQ(bad.size(), 5u);
  // One in-view point of host 1 flagged as not seen by the incoming keyframe.
  size_t flagged = 0;
  while (pts[flagged].host != 1) ++flagged;
  std::vector<uint8_t> out_of_view(pts.size(), 0);
  out_of_view[flagged] = 1;
  for (const bool out_of_view_leaves : {true, false}) {
    PhotometricBAOptions opt;
    opt.marginalize_out_of_view = out_of_view_leaves;
    std::vector<PhotometricBAKeyframe> k = kfs;
    const PhotometricMarginalization m = MarginalizePhotometricKeyframe(w.cam, opt, 0, &k, pts, out_of_view, nullptr);
    int marginalized = 0, dropped = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (pts[i].host == 0) {
        EXPECT_NE(m.fate[i], PointFate::kKept) << "point " << i << " kept with a leaving host";
        marginalized += m.fate[i] == PointFate::kMarginalized;
        dropped += m.fate[i] == PointFate::kDropped;
      } else if (i != flagged) {
        EXPECT_EQ(m.fate[i], PointFate::kKept) << "point " << i;
      }
    }
    for (size_t i : bad) EXPECT_EQ(m.fate[i], PointFate::kDropped) << "point " << i << " has no residual";
    EXPECT_GT(marginalized, 40);
    EXPECT_GE(dropped, 5);
    EXPECT_EQ(m.fate[flagged], out_of_view_leaves ? PointFate::kMarginalized : PointFate::kKept);
    EXPECT_EQ(m.num_marginalized, marginalized + (out_of_view_leaves ? 1 : 0));
    EXPECT_EQ(m.num_dropped, dropped);
  }
  // A prior naming a keyframe that is not in the window is refused.
  std::vector<PhotometricBAKeyframe> k = kfs;
  const PhotometricMarginalization m =
      MarginalizePhotometricKeyframe(w.cam, PhotometricBAOptions(), 0, &k, pts, {}, nullptr);
  std::vector<PhotometricBAKeyframe> other = w.Keyframes(w.T_true);  // still holds id 10
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(32, 32);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(32);
  other.erase(other.begin() + 1);  // id 11 missing
  EXPECT_THROW(AddPhotometricPrior(*m.prior, other, &H, &g), std::invalid_argument);
}

}  // namespace
}  // namespace dvio

namespace dvio {
namespace {

// The room at 15 % contrast (mean ~40, as dark as the field scene) seen from three keyframes,
// with the selected points of keyframe 0 at their true inverse depths. With flat_left > 0 the
// targets' (keyframes 1 and 2) columns left of it are painted flat at the image mean.
struct LowContrastWindow {
  testing::TestRoom room;
  PinholeCamera cam = testing::TestPinhole();
  std::vector<SE3> T;
  std::vector<ImagePyramid> pyr;
  std::vector<PhotometricBAPoint> points;

  explicit LowContrastWindow(int flat_left = 0) {
    const SE3 T0(SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3));
    T = {T0, T0 * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.02, 0.01)), Eigen::Vector3d(0.08, 0.01, 0.03)),
         T0 * SE3(SO3::Exp(Eigen::Vector3d(-0.01, -0.04, 0.02)), Eigen::Vector3d(0.16, -0.02, 0.05))};
    cv::Mat depth0;
    for (size_t k = 0; k < T.size(); ++k) {
      cv::Mat depth, low;
      room.Render(cam, T[k], &depth).convertTo(low, CV_32F, 0.15, 20.0);
      if (k == 0) {
        depth0 = depth;
      } else if (flat_left > 0) {
        low(cv::Rect(0, 0, flat_left, low.rows)).setTo(cv::mean(low)[0]);
      }
      pyr.emplace_back(low, 3);
    }
    AppendTruePoints(cam, pyr[0], depth0, 0, 600, &points);
  }
  std::vector<PhotometricBAKeyframe> Keyframes() const { return TestKeyframes(T, pyr); }
};

// ba.contrast_outlier_ratio on a low-contrast window (the room at 15 % contrast, mean ~40, as
// dark as the field scene): pairs of points at their true depths stay in, pairs of points
// whose depth is 3x off (they land on unrelated texture) are mostly under the fixed bound and
// mostly out with the contrast bound; off, the bound is the fixed one (the original states).
TEST(PhotometricBATest, ContrastOutlierBoundDropsMisalignedLowContrastPairs) {
  const LowContrastWindow w;
  const PinholeCamera& cam = w.cam;
  const std::vector<PhotometricBAKeyframe> kfs = w.Keyframes();
  std::vector<PhotometricBAPoint> pts = w.points;
  std::vector<bool> misaligned;
  for (size_t i = 0; i < pts.size(); ++i) {
    misaligned.push_back(i % 2 == 1);
    if (misaligned.back()) pts[i].idepth *= 3.0;
  }
  ASSERT_GT(pts.size(), 200u);
  auto inliers = [&](const PhotometricBAOptions& o, bool of_misaligned) {
    const PhotometricWindowSystem sys = LinearizePhotometricWindow(cam, o, kfs, pts);
    int n = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (misaligned[i] != of_misaligned) continue;
      for (int t = 1; t < static_cast<int>(kfs.size()); ++t) n += sys.pair[i * kfs.size() + t] == 1;
    }
    return n;
  };
  PhotometricBAOptions off, on;
  on.contrast_outlier_ratio = 2.0;
  const int aligned_off = inliers(off, false), aligned_on = inliers(on, false);
  const int wrong_off = inliers(off, true), wrong_on = inliers(on, true);
  // The fixed bound keeps most wrong pairs at this contrast (that is the problem).
  EXPECT_GT(wrong_off, aligned_off / 2) << "aligned " << aligned_off << " misaligned " << wrong_off;
  // The contrast bound drops at least a third of them and keeps the right ones.
  EXPECT_LT(wrong_on, wrong_off * 2 / 3) << wrong_on << " of " << wrong_off;
  EXPECT_GE(aligned_on, aligned_off * 95 / 100) << aligned_on << " of " << aligned_off;
  // Off is the fixed bound: a ratio of 0 gives the original system bit for bit.
  PhotometricBAOptions zero;
  zero.contrast_outlier_ratio = 0.0;
  zero.contrast_outlier_floor = 1e9;  // unused when off
  const PhotometricWindowSystem a = LinearizePhotometricWindow(cam, off, kfs, pts);
  const PhotometricWindowSystem b = LinearizePhotometricWindow(cam, zero, kfs, pts);
  EXPECT_TRUE(a.H == b.H && a.g == b.g && a.pair == b.pair);
}

// ba.min_target_gradient_ratio / min_target_gradient (flat targets, DSO's wJI2_sum test): the
// targets' left halves are painted flat at the image mean (a point that lands on flat
// background, as a wrong-depth silhouette point does on the field scene). At this contrast
// (15 %, as dark as the field) those pairs stay under the energy bound; with the relative
// test they are outliers and the pairs that land on texture stay in; the absolute bound at
// 32 drops the flat pairs too but also most textured ones at this contrast (why the relative
// test is the default).
TEST(PhotometricBATest, MinTargetGradientDropsPairsLandingOnFlatImage) {
  const int flat_right = testing::TestPinhole().width() / 2;  // targets are flat for x < flat_right
  const LowContrastWindow w(flat_right);
  const PinholeCamera& cam = w.cam;
  const std::vector<PhotometricBAKeyframe> kfs = w.Keyframes();
  const std::vector<PhotometricBAPoint>& pts = w.points;
  ASSERT_GT(pts.size(), 200u);
  // Used pairs landing well inside the flat part / well inside the textured part (a margin
  // of the pattern radius plus a pixel on each side of the border).
  auto used = [&](const PhotometricBAOptions& o, bool on_flat) {
    const PhotometricWindowSystem sys = LinearizePhotometricWindow(cam, o, kfs, pts);
    int n = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d X0 =
          Eigen::Vector3d((pts[i].pixel.x() - cam.cx()) / cam.fx(), (pts[i].pixel.y() - cam.cy()) / cam.fy(), 1.0) /
          pts[i].idepth;
      for (int t = 1; t < static_cast<int>(kfs.size()); ++t) {
        Eigen::Vector2d u;
        if (!cam.Project(kfs[t].T_w_c.inverse() * (kfs[0].T_w_c * X0), &u)) continue;
        const bool flat = u.x() < flat_right - 4, textured = u.x() > flat_right + 4;
        if (on_flat ? flat : textured) n += sys.pair[i * kfs.size() + t] == 1;
      }
    }
    return n;
  };
  PhotometricBAOptions off, on, absolute;
  off.min_target_gradient_ratio = 0.0;
  on.min_target_gradient_ratio = 0.2;
  absolute.min_target_gradient_ratio = 0.0;
  absolute.min_target_gradient = 32.0;
  const int flat_off = used(off, true), flat_on = used(on, true), flat_abs = used(absolute, true);
  const int textured_off = used(off, false), textured_on = used(on, false), textured_abs = used(absolute, false);
  // Off, the energy bound keeps most pairs on the flat part (that is the problem).
  EXPECT_GT(flat_off, 100) << "flat pairs in use without the test";
  // The relative test: (nearly) none of them is used, and the textured pairs stay.
  EXPECT_LT(flat_on, flat_off / 20) << flat_on << " of " << flat_off;
  EXPECT_GE(textured_on, textured_off * 95 / 100) << textured_on << " of " << textured_off;
  // The absolute bound: the flat pairs go, and so do most textured ones at this contrast.
  EXPECT_LT(flat_abs, flat_off / 20) << flat_abs << " of " << flat_off;
  EXPECT_LT(textured_abs, textured_off / 2) << textured_abs << " of " << textured_off;
  // The test only removes pairs the energy bound had kept (it never brings one in).
  const PhotometricWindowSystem a = LinearizePhotometricWindow(cam, off, kfs, pts);
  const PhotometricWindowSystem c = LinearizePhotometricWindow(cam, on, kfs, pts);
  int removed = 0, added = 0;
  for (size_t k = 0; k < a.pair.size(); ++k) {
    removed += a.pair[k] == 1 && c.pair[k] == 2;
    added += a.pair[k] != 1 && c.pair[k] == 1;
  }
  EXPECT_GT(removed, 100);
  EXPECT_EQ(added, 0);
}

}  // namespace
}  // namespace dvio
